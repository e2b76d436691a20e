# dgcs_cpu: the reference backend, plain loops; the ground truth of the tests.
file(GLOB DGCS_CPU_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(dgcs_cpu ${DGCS_CPU_SOURCES})
add_library(dgcs::cpu ALIAS dgcs_cpu)
target_include_directories(dgcs_cpu PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(dgcs_cpu PUBLIC dgcs_core)
set_target_properties(dgcs_cpu PROPERTIES EXPORT_NAME cpu OUTPUT_NAME dgcs_cpu)
