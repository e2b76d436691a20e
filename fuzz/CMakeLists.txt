# libFuzzer targets (docs/fuzzing.md). They need clang: configure a build folder of their own,
#   cmake -S . -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DDGCS_BUILD_FUZZ=ON \
#         -DDGCS_BUILD_TESTS=OFF -DDGCS_BUILD_BENCH=OFF -DDGCS_CUDA=OFF
#   ninja -C build-fuzz fuzz_scene_loader
# (scripts/fuzz-scene-loader.sh does this and runs it). Each target compiles the core sources it
# tests itself, so that they are instrumented (coverage, ASan, UBSan) like the harness.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "DGCS_BUILD_FUZZ=ON needs clang (-fsanitize=fuzzer); this build uses "
                      "${CMAKE_CXX_COMPILER_ID}. Configure a separate folder with -DCMAKE_CXX_COMPILER=clang++.")
endif()

set(DGCS_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer -g)

add_executable(fuzz_scene_loader
  fuzz_scene_loader.cpp
  ${PROJECT_SOURCE_DIR}/core/src/scene_json.cpp
  ${PROJECT_SOURCE_DIR}/core/src/atomic_file.cpp)
target_include_directories(fuzz_scene_loader PRIVATE ${PROJECT_SOURCE_DIR}/core/include)
target_link_libraries(fuzz_scene_loader PRIVATE nlohmann_json::nlohmann_json)
target_compile_options(fuzz_scene_loader PRIVATE ${DGCS_FUZZ_FLAGS})
target_link_options(fuzz_scene_loader PRIVATE ${DGCS_FUZZ_FLAGS})

# The safetensors / checkpoint loader (docs/nn.md).
add_executable(fuzz_safetensors
  fuzz_safetensors.cpp
  ${PROJECT_SOURCE_DIR}/core/src/nn_safetensors.cpp
  ${PROJECT_SOURCE_DIR}/core/src/nn_checkpoint.cpp
  ${PROJECT_SOURCE_DIR}/core/src/nn_model.cpp
  ${PROJECT_SOURCE_DIR}/core/src/nn_train_config.cpp
  ${PROJECT_SOURCE_DIR}/core/src/atomic_file.cpp)
target_include_directories(fuzz_safetensors PRIVATE ${PROJECT_SOURCE_DIR}/core/include)
target_link_libraries(fuzz_safetensors PRIVATE nlohmann_json::nlohmann_json)
target_compile_options(fuzz_safetensors PRIVATE ${DGCS_FUZZ_FLAGS})
target_link_options(fuzz_safetensors PRIVATE ${DGCS_FUZZ_FLAGS})
