# The single `fizzy` executable; one source file per subcommand.
add_executable(fizzy
  fizzy.cpp
  cmd_simulate.cpp
)
target_link_libraries(fizzy PRIVATE fizzy_dynamics CLI11::CLI11 fizzy_warnings)
