# The trajectory viewer behind `fizzy view`: trajectory CSV reader, design check, and the
# self-contained HTML page (three.js from Debian's libjs-three inlined at run time; the
# page's own HTML, CSS and script compiled in from assets/).
find_path(FIZZY_THREE_DIR three.min.js PATHS /usr/share/javascript/three NO_DEFAULT_PATH)
if(NOT FIZZY_THREE_DIR OR NOT EXISTS "${FIZZY_THREE_DIR}/examples/js/controls/OrbitControls.js")
  message(FATAL_ERROR "three.js not found: install libjs-three (scripts/install-deps.sh)")
endif()

set(_assets page.html viewer.css viewer.js)
set(_vars FIZZY_PAGE_HTML FIZZY_VIEWER_CSS FIZZY_VIEWER_JS)
foreach(_asset _var IN ZIP_LISTS _assets _vars)
  set(_file ${CMAKE_CURRENT_SOURCE_DIR}/assets/${_asset})
  file(READ ${_file} ${_var})
  string(FIND "${${_var}}" ")fizzy_asset\"" _clash)
  if(NOT _clash EQUAL -1)
    message(FATAL_ERROR "${_file} contains the raw-string delimiter )fizzy_asset\"")
  endif()
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_file})
endforeach()
configure_file(assets/assets.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/viewer_assets.cpp @ONLY)
# One long raw string per asset: longer than ISO C++'s minimum, fine for GCC and Clang.
set_source_files_properties(${CMAKE_CURRENT_BINARY_DIR}/viewer_assets.cpp
  PROPERTIES COMPILE_OPTIONS -Wno-overlength-strings)

add_library(fizzy_viewer
  trajectory.cpp
  html_writer.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/viewer_assets.cpp
)
target_link_libraries(fizzy_viewer PUBLIC fizzy_dynamics PRIVATE fizzy_warnings)
target_compile_definitions(fizzy_viewer PRIVATE FIZZY_THREE_DIR="${FIZZY_THREE_DIR}")
