cmake_minimum_required(VERSION 3.22)
project(dgcs VERSION 0.1.0 LANGUAGES CXX)

# Deep Generative Constraint Sampling: a library and the `dgcs` program.
# Layers (includes point one way): apps -> scenes -> core; cpu -> core; kernels -> core.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(DGCS_BUILD_TESTS "Build the GoogleTest suite" ON)
option(DGCS_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(DGCS_BUILD_FUZZ "Build libFuzzer targets (needs clang)" OFF)
set(DGCS_CUDA "AUTO" CACHE STRING "Build the CUDA backend: AUTO (where a toolkit is found), ON, OFF")

include(GNUInstallDirs)
# The dgcs libraries are shared (an installed tree then needs no private dependency of theirs
# at link time). Programs find their libraries through a relative RPATH: in the build tree
# (relocatable, e.g. to the GPU machine) and in an installed tree ($ORIGIN/../lib).
option(BUILD_SHARED_LIBS "Build the dgcs libraries as shared libraries" ON)
set(CMAKE_BUILD_RPATH_USE_ORIGIN ON)
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(DgcsDependencies)
include(DgcsCuda)

add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-Wall> $<$<COMPILE_LANGUAGE:CXX>:-Wextra>)
# GCC 12's IPA mod/ref analysis miscompiled a caller of panda::forward_kinematics<double> at -O1
# and above: after the call, frames 1-7 read as they were before it (found 2026-12-21 by
# PhysicsRows.PickPlaceArmLinksClearTheHeldObjectAndThePlacedObjectsCorners; a standalone
# reproduction gave the right frames with -O0 or -fno-ipa-modref and zeros with -O1..-O3). Off
# for GCC < 13, for C++ and for nvcc's host compiler.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-fno-ipa-modref> "$<$<COMPILE_LANGUAGE:CUDA>:SHELL:-Xcompiler -fno-ipa-modref>")
endif()

add_subdirectory(core)
add_subdirectory(cpu)
if(DGCS_WITH_CUDA)
  add_subdirectory(kernels)
endif()
add_subdirectory(scenes)
add_subdirectory(apps)
if(DGCS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(DGCS_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(DGCS_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()

include(DgcsInstall)
