#pragma once
// The page's own sources (viewer/assets/), compiled into the library by CMake so that
// `fizzy view` needs no file of the source tree at run time.
namespace fizzy::viewer::assets {

extern const char* const kPageHtml;   // assets/page.html, with {{TITLE}} ... {{APP}} slots
extern const char* const kViewerCss;  // assets/viewer.css
extern const char* const kViewerJs;   // assets/viewer.js

}  // namespace fizzy::viewer::assets
