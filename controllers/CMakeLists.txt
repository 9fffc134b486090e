# Goal-reaching task, controllers (VMC), evaluation harness, singularity study.
add_library(fizzy_controllers
  goal_task.cpp
  vmc.cpp
  evaluation.cpp
  lanes.cpp
  singularity.cpp
  trajectories.cpp
  constants.cpp
)
target_link_libraries(fizzy_controllers PUBLIC fizzy_dynamics Threads::Threads PRIVATE fizzy_warnings)
