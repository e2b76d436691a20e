# dgcs_cpu: the reference backend, plain loops (the network ops' float products register-tiled,
# in the loops' order); the ground truth of the tests.
file(GLOB DGCS_CPU_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(dgcs_cpu ${DGCS_CPU_SOURCES})
add_library(dgcs::cpu ALIAS dgcs_cpu)
target_include_directories(dgcs_cpu PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(dgcs_cpu PUBLIC dgcs_core)
set_target_properties(dgcs_cpu PROPERTIES EXPORT_NAME cpu OUTPUT_NAME dgcs_cpu)

# The network ops' sums are pinned bit for bit (tests/test_nn_threads.cpp, test_nn_port.cpp):
# never contract a product and a sum into an FMA, even where a build adds -march (docs/nn.md,
# "Threads and speed"). nn_gemm.cpp chooses its AVX kernels at run time (no -mavx needed).
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(src/nn_ops.cpp src/nn_gemm.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
endif()
