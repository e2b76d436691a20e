# dgcs_dataset: datasets of diverse solutions (generate / resume / verify / inspect, optionally
# sharded over MPI ranks; reading them back, for training too). docs/dataset-format.md.
file(GLOB DGCS_DATASET_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(dgcs_dataset ${DGCS_DATASET_SOURCES})
add_library(dgcs::dataset ALIAS dgcs_dataset)
target_include_directories(dgcs_dataset PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(dgcs_dataset PUBLIC dgcs_scenes dgcs_projection dgcs_core PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(dgcs_dataset PRIVATE DGCS_DATASET_VERSION="${PROJECT_VERSION}")
set_target_properties(dgcs_dataset PROPERTIES EXPORT_NAME dataset OUTPUT_NAME dgcs_dataset)

# MPI is optional: where OpenMPI (or another MPI) is found, `mpirun -np K dgcs dataset generate`
# splits the shards across ranks. DGCS_DATASET_MPI=OFF builds without it even where found.
option(DGCS_DATASET_MPI "Build dataset generation with MPI where an MPI is found" ON)
# A static build would export MPI::MPI_CXX in dgcs_dataset's link interface, which
# cmake/DgcsInstall.cmake does not re-find: MPI is left out of static builds.
if(DGCS_DATASET_MPI AND NOT BUILD_SHARED_LIBS)
  message(STATUS "dgcs: static build, dataset generation without MPI")
  set(DGCS_DATASET_MPI OFF)
endif()
if(DGCS_DATASET_MPI)
  find_package(MPI COMPONENTS CXX QUIET)
endif()
if(DGCS_DATASET_MPI AND MPI_CXX_FOUND)
  target_link_libraries(dgcs_dataset PRIVATE MPI::MPI_CXX)
  target_compile_definitions(dgcs_dataset PRIVATE DGCS_WITH_MPI=1 DGCS_MPIEXEC="${MPIEXEC_EXECUTABLE}")
  message(STATUS "dgcs: dataset generation with MPI (${MPIEXEC_EXECUTABLE})")
else()
  message(STATUS "dgcs: dataset generation without MPI")
endif()

