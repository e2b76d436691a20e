# Install rules and the package config: after `cmake --install build --prefix P`, a user's
# project finds dgcs with find_package(dgcs CONFIG REQUIRED) (CMAKE_PREFIX_PATH=P) and links
# dgcs::core, dgcs::cpu, dgcs::scenes, dgcs::projection, dgcs::dataset (and dgcs::kernels where
# the CUDA backend was built).
include(CMakePackageConfigHelpers)

set(DGCS_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/dgcs)

# The libraries to install are found, not listed: every library target of the project that sets
# an EXPORT_NAME (dgcs_core -> dgcs::core, ...; a new library only has to follow that). Its
# folder's include/ holds its public headers.
function(_dgcs_collect_libraries dir)
  get_property(_targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
  foreach(_t IN LISTS _targets)
    get_target_property(_type ${_t} TYPE)
    get_target_property(_export_name ${_t} EXPORT_NAME)
    if(_type MATCHES "^(STATIC|SHARED)_LIBRARY$" AND _export_name)
      set_property(GLOBAL APPEND PROPERTY DGCS_INSTALL_LIBRARIES ${_t})
    endif()
  endforeach()
  get_property(_subdirs DIRECTORY ${dir} PROPERTY SUBDIRECTORIES)
  foreach(_d IN LISTS _subdirs)
    _dgcs_collect_libraries(${_d})
  endforeach()
endfunction()
set_property(GLOBAL PROPERTY DGCS_INSTALL_LIBRARIES "")
_dgcs_collect_libraries(${PROJECT_SOURCE_DIR})
get_property(_dgcs_libs GLOBAL PROPERTY DGCS_INSTALL_LIBRARIES)
set(_dgcs_include_roots "")
foreach(_t IN LISTS _dgcs_libs)
  get_target_property(_dir ${_t} SOURCE_DIR)
  if(EXISTS ${_dir}/include)
    list(APPEND _dgcs_include_roots ${_dir}/include)
  endif()
endforeach()
list(REMOVE_DUPLICATES _dgcs_include_roots)
message(STATUS "dgcs: installs ${_dgcs_libs}")

# A static library's private dependencies become part of its link interface. Debian's OpenCV
# has no CMake config, so the one interface target that stands for it travels in the export set.
set(_dgcs_export_targets ${_dgcs_libs})
if(NOT BUILD_SHARED_LIBS)
  list(APPEND _dgcs_export_targets dgcs_opencv)
endif()

install(TARGETS ${_dgcs_export_targets}
  EXPORT dgcsTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS dgcs RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The shipped models and their cards, where an installed dgcs looks (bin/../share/dgcs/models:
# apps/dgcs/shipped_models.cpp).
if(EXISTS ${PROJECT_SOURCE_DIR}/models)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/models/ DESTINATION ${CMAKE_INSTALL_DATADIR}/dgcs/models
    FILES_MATCHING PATTERN "*.safetensors" PATTERN "*-pool.npz" PATTERN "*.md")
endif()

foreach(_root IN LISTS _dgcs_include_roots)
  install(DIRECTORY ${_root}/
    DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
    FILES_MATCHING PATTERN "*.h" PATTERN "*.hpp" PATTERN "*.cuh")
endforeach()

# The config re-finds the packages that the exported link interfaces name. They are read off
# the targets, so a dependency made PUBLIC later is not forgotten here.
set(_dgcs_iface "")
foreach(_t IN LISTS _dgcs_export_targets)
  get_target_property(_libs ${_t} INTERFACE_LINK_LIBRARIES)
  if(_libs)
    list(APPEND _dgcs_iface ${_libs})
  endif()
endforeach()
set(DGCS_CONFIG_DEPENDENCIES "")
set(_dgcs_known "")
macro(_dgcs_dependency regex code)
  if(_dgcs_iface MATCHES "${regex}")
    string(APPEND DGCS_CONFIG_DEPENDENCIES "${code}\n")
  endif()
  list(APPEND _dgcs_known "${regex}")
endmacro()
_dgcs_dependency("Threads::" "find_dependency(Threads)")
_dgcs_dependency("Eigen3::" "find_dependency(Eigen3 3.3 NO_MODULE)")
_dgcs_dependency("nlohmann_json::" "find_dependency(nlohmann_json 3)")
_dgcs_dependency("ZLIB::" "find_dependency(ZLIB)")
_dgcs_dependency("(^|[;<>:])fcl($|[;>])" "find_dependency(fcl)")
_dgcs_dependency("PkgConfig::IPOPT" "find_dependency(PkgConfig)\npkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)")
_dgcs_dependency("CUDA::" "find_dependency(CUDAToolkit)")
# Anything else imported (a `::` name that is not ours) would leave the config broken: say so.
foreach(_lib IN LISTS _dgcs_iface)
  string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" _lib "${_lib}")
  if(_lib MATCHES "::" AND NOT _lib MATCHES "^dgcs::")
    set(_ok OFF)
    foreach(_re IN LISTS _dgcs_known)
      if(_lib MATCHES "${_re}")
        set(_ok ON)
      endif()
    endforeach()
    if(NOT _ok)
      message(WARNING "dgcs: the exported link interface names ${_lib}; teach cmake/DgcsInstall.cmake "
                      "to find_dependency() its package, or installed dgcs cannot be used")
    endif()
  endif()
endforeach()
set(DGCS_CONFIG_HAS_KERNELS ${DGCS_WITH_CUDA})

install(EXPORT dgcsTargets NAMESPACE dgcs:: FILE dgcsTargets.cmake DESTINATION ${DGCS_INSTALL_CMAKEDIR})
configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/dgcsConfig.cmake.in
  ${PROJECT_BINARY_DIR}/dgcsConfig.cmake
  INSTALL_DESTINATION ${DGCS_INSTALL_CMAKEDIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/dgcsConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/dgcsConfig.cmake ${PROJECT_BINARY_DIR}/dgcsConfigVersion.cmake
  DESTINATION ${DGCS_INSTALL_CMAKEDIR})
