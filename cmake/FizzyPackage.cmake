# The installable CMake package and the run-time data layout (docs/python.md, "C++ users").
#
#   cmake --install build --prefix P
#
# puts the headers in P/include/fizzy/<module>/*.hpp, the static libraries in P/lib, the
# `fizzy` command in P/bin, the figure scripts in P/share/fizzy/scripts, the Python module
# in P/lib/python3/dist-packages/fizzy (when built) and the package in P/lib/cmake/fizzy, so
# that another project writes
#
#   find_package(fizzy CONFIG REQUIRED)            # -DCMAKE_PREFIX_PATH=P
#   target_link_libraries(app PRIVATE fizzy::dynamics fizzy::controllers)
#
# The same fizzy:: names exist in the build tree (ALIAS targets) for add_subdirectory users.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# One library per module folder; a module that is added later joins by being a target.
set(_fizzy_modules common dynamics controllers learning optimize validation experiments viewer)
set(_fizzy_export_targets)
foreach(_m IN LISTS _fizzy_modules)
  if(TARGET fizzy_${_m})
    list(APPEND _fizzy_export_targets fizzy_${_m})
    set_target_properties(fizzy_${_m} PROPERTIES EXPORT_NAME ${_m})
    add_library(fizzy::${_m} ALIAS fizzy_${_m})
    install(DIRECTORY ${PROJECT_SOURCE_DIR}/${_m}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/fizzy/${_m}
            FILES_MATCHING PATTERN "*.hpp")
  endif()
endforeach()
# Link-only helpers of the static libraries: the OpenBLAS and MuJoCo library files (absolute
# Debian paths) and the warning flags (which a LINK_ONLY use never applies to consumers).
foreach(_t openblas mujoco warnings)
  list(APPEND _fizzy_export_targets fizzy_${_t})
  set_target_properties(fizzy_${_t} PROPERTIES EXPORT_NAME ${_t})
endforeach()

install(TARGETS ${_fizzy_export_targets} EXPORT fizzyTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/fizzy)
install(TARGETS fizzy RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(EXPORT fizzyTargets NAMESPACE fizzy:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/fizzy)

configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/fizzyConfig.cmake.in
  ${PROJECT_BINARY_DIR}/fizzyConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/fizzy)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/fizzyConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/fizzyConfig.cmake ${PROJECT_BINARY_DIR}/fizzyConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/fizzy)

# Figure scripts at run time (common/resources.hpp): <build>/share/fizzy/scripts mirrors
# the installed <prefix>/share/fizzy/scripts, so binaries find them relative to themselves
# in both trees. configure_file re-copies a script whenever it changes.
file(GLOB _fizzy_scripts CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/scripts/*.py)
foreach(_s IN LISTS _fizzy_scripts)
  get_filename_component(_name ${_s} NAME)
  configure_file(${_s} ${PROJECT_BINARY_DIR}/share/fizzy/scripts/${_name} COPYONLY)
endforeach()
install(FILES ${_fizzy_scripts} DESTINATION ${CMAKE_INSTALL_DATADIR}/fizzy/scripts)
