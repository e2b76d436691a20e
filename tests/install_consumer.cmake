# ctest's install_consumer: installs the build tree into a fresh prefix, then configures, builds
# and runs tests/consumer (a user's project: find_package(dgcs)) against it, and runs the
# installed `dgcs` program. Run as:
#   cmake -DBUILD_DIR=... -DSOURCE_DIR=... -DWORK_DIR=... -DGENERATOR=... [-DCXX_COMPILER=...]
#         -P install_consumer.cmake
foreach(v BUILD_DIR SOURCE_DIR WORK_DIR GENERATOR)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "install_consumer.cmake: -D${v}=... is required")
  endif()
endforeach()

function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  message(STATUS "${what}:\n${out}${err}")
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "install_consumer: ${what} failed (exit ${rc})")
  endif()
  set(last_output "${out}${err}" PARENT_SCOPE)
endfunction()

set(compiler "")
if(CXX_COMPILER)
  set(compiler -DCMAKE_CXX_COMPILER=${CXX_COMPILER})  # the compiler dgcs was built with
endif()
set(prefix ${WORK_DIR}/prefix)
set(consumer_build ${WORK_DIR}/build)
set(scratch ${WORK_DIR}/scratch)
file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${scratch})

run("cmake --install" ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix})

# Every installed header points only at installed headers: each quoted include names a file next
# to the header or under the installed include folder (no absolute path, no ".."), and each
# <dgcs/...> include an installed one. (The consumer below then compiles each header on its own.)
set(include_dir ${prefix}/include)
file(GLOB_RECURSE installed_headers RELATIVE ${include_dir} ${include_dir}/*.h ${include_dir}/*.hpp ${include_dir}/*.cuh)
if(NOT installed_headers)
  message(FATAL_ERROR "install_consumer: no header installed under ${include_dir}")
endif()
set(dangling "")
foreach(h IN LISTS installed_headers)
  get_filename_component(h_dir ${include_dir}/${h} DIRECTORY)
  file(STRINGS ${include_dir}/${h} lines REGEX "^[ \t]*#[ \t]*include[ \t]*[\"<]")
  foreach(line IN LISTS lines)
    if(line MATCHES "#[ \t]*include[ \t]*\"([^\"]+)\"")
      set(inc ${CMAKE_MATCH_1})
      if(IS_ABSOLUTE "${inc}" OR inc MATCHES "(^|/)\\.\\.(/|$)"
         OR NOT (EXISTS ${h_dir}/${inc} OR EXISTS ${include_dir}/${inc}))
        list(APPEND dangling "${h}: #include \"${inc}\"")
      endif()
    elseif(line MATCHES "#[ \t]*include[ \t]*<(dgcs/[^>]+)>")
      if(NOT EXISTS ${include_dir}/${CMAKE_MATCH_1})
        list(APPEND dangling "${h}: #include <${CMAKE_MATCH_1}>")
      endif()
    endif()
  endforeach()
endforeach()
if(dangling)
  list(JOIN dangling "\n  " dangling)
  message(FATAL_ERROR "install_consumer: installed headers include files that are not installed:\n  ${dangling}")
endif()
list(LENGTH installed_headers n_headers)
message(STATUS "install_consumer: ${n_headers} installed headers include installed headers only")

# Only the installed tree may be found: CMAKE_PREFIX_PATH names it, the source and build trees
# are never searched (no package registry), and the found dgcs_DIR is checked below.
run("configure the consumer" ${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${consumer_build} -G ${GENERATOR}
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=${prefix} ${compiler}
    -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF -DCMAKE_FIND_USE_SYSTEM_PACKAGE_REGISTRY=OFF
    -DDGCS_INSTALLED_INCLUDE_DIR=${include_dir})
file(STRINGS ${consumer_build}/CMakeCache.txt found REGEX "^dgcs_DIR:")
string(FIND "${found}" "${prefix}/" at)
if(NOT at GREATER -1)
  message(FATAL_ERROR "install_consumer: the consumer found dgcs elsewhere: ${found} (expected under ${prefix})")
endif()
run("build the consumer" ${CMAKE_COMMAND} --build ${consumer_build})
run("run the consumer" ${consumer_build}/consumer ${scratch})

# The installed program runs from the prefix alone (its RPATH finds the installed libraries).
run("run the installed dgcs" ${prefix}/bin/dgcs --help)
if(NOT last_output MATCHES "usage: dgcs")
  message(FATAL_ERROR "install_consumer: the installed dgcs printed no usage")
endif()
# ... and finds its shipped model without --model (share/dgcs/models)
run("a scene for the installed dgcs" ${prefix}/bin/dgcs scene new --task pick-place --seed 3 --out ${scratch}/scene.json)
run("sample with the installed shipped model" ${prefix}/bin/dgcs sample --scene ${scratch}/scene.json --n 4 --device cpu
    --out ${scratch}/seeds.npz)
if(NOT last_output MATCHES "share/dgcs/models/pick-place.safetensors")
  message(FATAL_ERROR "install_consumer: the installed dgcs did not use share/dgcs/models: ${last_output}")
endif()
message(STATUS "install_consumer: ok")
