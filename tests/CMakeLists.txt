# GoogleTest suite: every tests/test_*.cpp goes into one binary. CPU tests always run;
# GPU tests (tests/gpu/) compare with the CPU reference and skip where no GPU is.
find_package(GTest REQUIRED)
include(GoogleTest)
file(GLOB DGCS_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/gpu/test_*.cpp)
add_executable(dgcs_tests ${DGCS_TEST_SOURCES})
target_link_libraries(dgcs_tests PRIVATE dgcs_scenes dgcs_cpu dgcs_core fcl nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
target_compile_definitions(dgcs_tests PRIVATE DGCS_SOURCE_DIR="${PROJECT_SOURCE_DIR}" DGCS_BINARY_DIR="${PROJECT_BINARY_DIR}"
  DGCS_CLI="$<TARGET_FILE:dgcs>")
add_dependencies(dgcs_tests dgcs)
gtest_discover_tests(dgcs_tests DISCOVERY_TIMEOUT 60)
# The float kernels' SSE path (cpu/src/nn_gemm.cpp, taken where the CPU has no AVX) must give the
# same bits as the AVX path and the serial loops: the bit-exact tests again with it forced.
add_test(NAME nn_kernels_sse COMMAND dgcs_tests --gtest_filter=NnThreads.*:NnPort.*)
set_tests_properties(nn_kernels_sse PROPERTIES ENVIRONMENT DGCS_NN_SIMD=sse)
# ... and on the AVX path where the CPU has AVX-512 (nn_gemm.cpp takes the widest by default).
add_test(NAME nn_kernels_avx COMMAND dgcs_tests --gtest_filter=NnThreads.*:NnPort.*)
set_tests_properties(nn_kernels_avx PROPERTIES ENVIRONMENT DGCS_NN_SIMD=avx)

# GPU tests are compiled in every build: without CUDA they report themselves skipped, saying why.
if(DGCS_WITH_CUDA)
  target_link_libraries(dgcs_tests PRIVATE dgcs_kernels)
  target_compile_definitions(dgcs_tests PRIVATE DGCS_WITH_CUDA=1)
endif()

# `cmake --install` and find_package(dgcs): a tiny user project built against the installed tree.
add_test(NAME install_consumer
  COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_consumer -DGENERATOR=${CMAKE_GENERATOR}
    -DCXX_COMPILER=${CMAKE_CXX_COMPILER} -P ${CMAKE_CURRENT_SOURCE_DIR}/install_consumer.cmake)
set_tests_properties(install_consumer PROPERTIES TIMEOUT 600)

# The include rules of docs/architecture.md (grep over core, cpu, kernels, scenes), and the
# script's own check that it catches one violation of each rule.
find_program(DGCS_BASH bash REQUIRED)
add_test(NAME check_includes COMMAND ${DGCS_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/check_includes.sh ${PROJECT_SOURCE_DIR})
add_test(NAME check_includes_self_test COMMAND ${DGCS_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/check_includes.sh --self-test)

# The projection library (core/projection/) and its tests (test_projection_*.cpp).
target_link_libraries(dgcs_tests PRIVATE dgcs_projection)
target_link_libraries(dgcs_tests PRIVATE dgcs_dataset)  # tests/test_dataset_*.cpp: scenes/dataset/
# test_projection_threads.cpp dlopens libdgcs_rusage_thread.so from the build tree.
add_dependencies(dgcs_tests dgcs_rusage_thread)
target_compile_definitions(dgcs_tests PRIVATE DGCS_RUSAGE_THREAD_LIB="$<TARGET_FILE:dgcs_rusage_thread>")
