# Benchmark sections for `fizzy bench` (bench/bench_section.hpp): one library, one source
# per area. Figures go to docs/performance.md; nothing here is a timed test.
add_library(fizzy_bench dynamics_bench.cpp mujoco_bench.cpp learning_bench.cpp hybrid_bench.cpp
                        lanes_bench.cpp)
target_include_directories(fizzy_bench PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(fizzy_bench PUBLIC fizzy_dynamics nlohmann_json::nlohmann_json
                                  PRIVATE fizzy_warnings)
# The MuJoCo section (bench/mujoco_bench.hpp) runs the same work on both backends.
target_link_libraries(fizzy_bench PUBLIC fizzy_validation)
# The learning section (bench/learning_bench.hpp) times PPO and SAC on Fizzy.
target_link_libraries(fizzy_bench PUBLIC fizzy_learning)
# The lanes section (bench/lanes_bench.hpp) times the design-search proxy.
target_link_libraries(fizzy_bench PUBLIC fizzy_optimize)
# A callgrind driver for the 20-trial VMC proxy (bench/proxy_driver.cpp; not a test).
add_executable(proxy_driver proxy_driver.cpp)
target_link_libraries(proxy_driver PRIVATE fizzy_controllers fizzy_warnings)
# A callgrind and CPU driver for the 16-env VecEnv (bench/vec_env_driver.cpp; not a test).
add_executable(vec_env_driver vec_env_driver.cpp)
target_link_libraries(vec_env_driver PRIVATE fizzy_learning fizzy_warnings)
