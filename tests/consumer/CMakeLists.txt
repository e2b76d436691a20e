# A user's project: builds against an installed dgcs (tests/install_consumer.cmake runs it).
cmake_minimum_required(VERSION 3.22)
project(dgcs_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(dgcs CONFIG REQUIRED)
message(STATUS "dgcs ${dgcs_VERSION} from ${dgcs_DIR} (kernels: ${dgcs_HAS_KERNELS})")

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE dgcs::core dgcs::cpu dgcs::scenes)
if(TARGET dgcs::projection)
  target_link_libraries(consumer PRIVATE dgcs::projection)
endif()
if(TARGET dgcs::kernels)
  target_link_libraries(consumer PRIVATE dgcs::kernels)
  target_compile_definitions(consumer PRIVATE CONSUMER_HAS_KERNELS=1)
endif()
