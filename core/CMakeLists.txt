# dgcs_core: no CUDA, no OpenCV. Math shared with kernels, the robot model, the problem
# (variables, constraints, graph), file formats.
file(GLOB DGCS_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(dgcs_core ${DGCS_CORE_SOURCES})
add_library(dgcs::core ALIAS dgcs_core)
target_include_directories(dgcs_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(dgcs_core PUBLIC Threads::Threads PRIVATE nlohmann_json::nlohmann_json ZLIB::ZLIB)
set_target_properties(dgcs_core PROPERTIES EXPORT_NAME core OUTPUT_NAME dgcs_core)

# The projection (Ipopt) library, dgcs_projection: its own folder, core/projection/.
add_subdirectory(projection)
