# Experiments above learning/, optimize/ and validation/: the stage engine (cache, resume,
# locks, child processes), the one place that draws figures, report writing and the
# paper's published numbers, and the studies built from them (`fizzy reproduce`).
add_library(fizzy_experiments
  process.cpp
  stage_engine.cpp
  figures.cpp
  report.cpp
  reproduce.cpp
)
target_include_directories(fizzy_experiments PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(fizzy_experiments
  PUBLIC fizzy_common fizzy_dynamics nlohmann_json::nlohmann_json
  PRIVATE fizzy_warnings)
# figures.cpp runs the plot scripts in scripts/ of this source tree.
target_compile_definitions(fizzy_experiments PRIVATE FIZZY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
