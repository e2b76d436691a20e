# dgcs_scenes: the tasks (instance sampling, constraint graph assembly, rendering to tau).
file(GLOB DGCS_SCENES_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(dgcs_scenes ${DGCS_SCENES_SOURCES})
add_library(dgcs::scenes ALIAS dgcs_scenes)
target_include_directories(dgcs_scenes PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(dgcs_scenes PUBLIC dgcs_core dgcs_projection PRIVATE dgcs_opencv)
set_target_properties(dgcs_scenes PROPERTIES EXPORT_NAME scenes OUTPUT_NAME dgcs_scenes)
# The dataset library, dgcs_dataset: its own folder, scenes/dataset/.
add_subdirectory(dataset)
