# itorl_envs: the Env and TaskSuite interfaces, the suite registry, VecEnv; one folder per domain
# (maze/: the demo-navigation maze on Box2D; manip/: table-top manipulation on ODE;
# control/: Reacher and Pusher on MuJoCo). No torch here (ARCHITECTURE.md).
add_library(itorl_envs
  conformance.cpp
  env.cpp
  policy_expert.cpp
  registry.cpp
  task_suite.cpp
  vec_env.cpp
  maze/maze_domain.cpp
  maze/maze_env.cpp
  maze/maze_expert.cpp
  maze/maze_layout.cpp
  maze/maze_obstacles.cpp
  maze/maze_options.cpp
  maze/maze_picture.cpp
  maze/maze_suite.cpp
  manip/manip_domain.cpp
  manip/manip_env.cpp
  manip/manip_expert.cpp
  manip/manip_options.cpp
  manip/manip_suite.cpp
  manip/manip_world.cpp
  control/control_domain.cpp
  control/control_env.cpp
  control/control_expert.cpp
  control/control_models.cpp
  control/control_options.cpp
  control/control_suite.cpp
  control/mujoco_model.cpp)
itorl_target_settings(itorl_envs)
target_link_libraries(itorl_envs PUBLIC itorl_core PRIVATE box2d::box2d PkgConfig::ODE mujoco::mujoco)
