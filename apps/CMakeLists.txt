# The single `fizzy` executable; one source file per subcommand.
add_executable(fizzy
  fizzy.cpp
  cmd_simulate.cpp
  cmd_evaluate.cpp
  cmd_singularity.cpp
  cmd_reproduce.cpp
  cmd_optimize.cpp
  cmd_validate.cpp
  cmd_train.cpp
  cmd_bench.cpp
  cmd_view.cpp
  cmd_study.cpp
  cmd_codesign.cpp
  cmd_calibrate.cpp
)
target_link_libraries(fizzy PRIVATE fizzy_dynamics fizzy_controllers CLI11::CLI11 fizzy_warnings)
target_link_libraries(fizzy PRIVATE fizzy_optimize)
target_link_libraries(fizzy PRIVATE fizzy_validation)
target_link_libraries(fizzy PRIVATE fizzy_learning)
target_link_libraries(fizzy PRIVATE fizzy_experiments)
target_link_libraries(fizzy PRIVATE fizzy_bench)
target_link_libraries(fizzy PRIVATE fizzy_viewer)
target_link_libraries(fizzy PRIVATE fizzy_experiments)
target_compile_definitions(fizzy PRIVATE FIZZY_VERSION="${PROJECT_VERSION}")
