# Learned controllers (paper §II-C, Appendix A-2): networks, Adam, normalizers, PPO, SAC,
# vectorized environments (Pendulum-v1, the Fizzy goal task), policy files, training runs.
add_library(fizzy_learning
  thread_pool.cpp
  network.cpp
  pendulum.cpp
  vec_env.cpp
  policy.cpp
  ppo.cpp
  sac.cpp
  fizzy_env.cpp
  train.cpp
  pendulum_eval.cpp
  policy_controller.cpp
  design_training.cpp
  design_distribution.cpp
  design_env.cpp
)
target_link_libraries(fizzy_learning
  PUBLIC fizzy_common fizzy_controllers Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE fizzy_warnings fizzy_openblas)
