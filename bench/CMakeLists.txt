# Google Benchmark programs: each bench/bench_*.cpp is its own executable (build/bench/bench_*).
# Each ends with BENCHMARK_MAIN(). They are built with everything else but not run by ctest;
# run one by hand: build/bench/bench_NAME --benchmark_out=out/bench/NAME.json
find_package(benchmark REQUIRED)
# What a bench needs beyond dgcs_cpu, dgcs_scenes and dgcs_core (each library links here, from
# this folder: no library reaches into bench/).
set(DGCS_BENCH_LINKS_bench_projection dgcs_projection)
set(DGCS_BENCH_LINKS_bench_physics_rows dgcs_projection)
set(DGCS_BENCH_LINKS_bench_dataset dgcs_dataset dgcs_projection nlohmann_json::nlohmann_json)
set(DGCS_BENCH_LINKS_bench_batched dgcs_projection nlohmann_json::nlohmann_json)
set(DGCS_BENCH_LINKS_bench_pool_waste dgcs_projection nlohmann_json::nlohmann_json)
set(DGCS_BENCH_LINKS_bench_trials dgcs_dataset dgcs_projection nlohmann_json::nlohmann_json)  # + dgcs_cpu's network backend: --seeder deep
file(GLOB DGCS_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(_src IN LISTS DGCS_BENCH_SOURCES)
  get_filename_component(_name ${_src} NAME_WE)
  add_executable(${_name} ${_src})
  target_link_libraries(${_name} PRIVATE dgcs_cpu dgcs_scenes dgcs_core ${DGCS_BENCH_LINKS_${_name}} benchmark::benchmark)
  if(DGCS_WITH_CUDA)
    target_link_libraries(${_name} PRIVATE dgcs_kernels CUDA::cudart)
    target_compile_definitions(${_name} PRIVATE DGCS_WITH_CUDA=1)
  endif()
endforeach()
