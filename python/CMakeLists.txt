# The `fizzy` Python module (docs/python.md): pybind11 bindings over the same libraries as
# the `fizzy` command, for Debian's /usr/bin/python3. The build tree holds an importable
# package in <build>/python/fizzy (the compiled core _fizzy*.so beside the Python files);
# scripts/build.sh points Debian's site folder at it, `cmake --install` copies it to
# <prefix>/lib/python3/dist-packages/fizzy.
set(PYBIND11_FINDPYTHON ON)
set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python for the fizzy module (Debian's)")
find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.6 CONFIG REQUIRED)

# NO_EXTRAS: no LTO (the libraries are not LTO objects; it only slows the link down).
pybind11_add_module(_fizzy MODULE NO_EXTRAS src/module.cpp)
target_include_directories(_fizzy PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(_fizzy PRIVATE fizzy_controllers fizzy_learning fizzy_optimize fizzy_validation fizzy_warnings)
set_target_properties(_fizzy PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/fizzy)

# The pure-Python part, copied beside the core (re-copied when a file changes).
file(GLOB _fizzy_py CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fizzy/*.py)
foreach(_f IN LISTS _fizzy_py)
  get_filename_component(_name ${_f} NAME)
  configure_file(${_f} ${CMAKE_CURRENT_BINARY_DIR}/fizzy/${_name} COPYONLY)
endforeach()
set(FIZZY_PYTHON_PACKAGE_DIR ${CMAKE_CURRENT_BINARY_DIR} CACHE INTERNAL "Folder holding the built fizzy package")

set(FIZZY_PYTHON_INSTALL_DIR lib/python3/dist-packages CACHE STRING
    "Where cmake --install puts the fizzy package, relative to the prefix (Debian's layout)")
install(TARGETS _fizzy LIBRARY DESTINATION ${FIZZY_PYTHON_INSTALL_DIR}/fizzy)
install(FILES ${_fizzy_py} DESTINATION ${FIZZY_PYTHON_INSTALL_DIR}/fizzy)
