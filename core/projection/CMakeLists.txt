# dgcs_projection: the projection onto the constraint manifold (Ipopt TNLP, the worker-process
# pool, the Rand / Rand Data seeders). Its own library so that users of dgcs_core need no Ipopt;
# Ipopt stays a private dependency (no Ipopt header in its public headers). Part of the core
# layer: it includes core headers only (never scenes, cpu or kernels; tests/check_includes.sh).
file(GLOB DGCS_PROJECTION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(dgcs_projection ${DGCS_PROJECTION_SOURCES})
add_library(dgcs::projection ALIAS dgcs_projection)
target_include_directories(dgcs_projection PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(dgcs_projection PUBLIC dgcs_core PRIVATE PkgConfig::IPOPT)
set_target_properties(dgcs_projection PROPERTIES EXPORT_NAME projection OUTPUT_NAME dgcs_projection)

# libdgcs_hsl.so: our thread-safe block LDL^T behind the MA27 entry points (ma27id_/ad_/bd_/cd_),
# which Ipopt 3.11 loads at run time (LSL_loadHSL) for linear_solver "dense" (projector.h).
# Not linked: the projector dlopens it through Ipopt from the folder of libdgcs_projection.so,
# so both are built into (and installed to) the same folder.
add_library(dgcs_hsl MODULE ${CMAKE_CURRENT_SOURCE_DIR}/src/hsl/hsl_dense_ldlt.cpp)
target_link_libraries(dgcs_hsl PRIVATE lapack)
set_target_properties(dgcs_hsl PROPERTIES OUTPUT_NAME dgcs_hsl PREFIX "lib")  # same folder as dgcs_projection
add_dependencies(dgcs_projection dgcs_hsl)
install(TARGETS dgcs_hsl LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})

# libdgcs_rusage_thread.so: getrusage(RUSAGE_SELF) answered per thread, for processes that run
# projections on threads (pool.h: project_all_threads). Opt-in: LD_PRELOAD it.
add_library(dgcs_rusage_thread MODULE ${CMAKE_CURRENT_SOURCE_DIR}/src/rusage/rusage_thread.cpp)
set_target_properties(dgcs_rusage_thread PROPERTIES OUTPUT_NAME dgcs_rusage_thread PREFIX "lib")
install(TARGETS dgcs_rusage_thread LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
