# The `dgcs` command-line program: one file per subcommand (apps/dgcs/cmd_*.cpp).
file(GLOB DGCS_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/dgcs/*.cpp)
add_executable(dgcs ${DGCS_APP_SOURCES})
target_link_libraries(dgcs PRIVATE dgcs_scenes dgcs_cpu dgcs_core nlohmann_json::nlohmann_json)
if(DGCS_WITH_CUDA)
  target_link_libraries(dgcs PRIVATE dgcs_kernels)
  target_compile_definitions(dgcs PRIVATE DGCS_WITH_CUDA=1)
endif()

# `dgcs solve` (cmd_solve.cpp) projects seeds with Ipopt.
target_link_libraries(dgcs PRIVATE dgcs_projection)
target_link_libraries(dgcs PRIVATE dgcs_dataset)  # `dgcs dataset` (cmd_dataset.cpp): scenes/dataset/
