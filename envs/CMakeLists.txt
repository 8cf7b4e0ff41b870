# itorl_envs: the Env interface, the demo-navigation maze (Box2D), experts and task suites.
# No torch here (ARCHITECTURE.md).
add_library(itorl_envs
  maze_env.cpp
  maze_expert.cpp
  maze_layout.cpp
  maze_obstacles.cpp
  maze_options.cpp
  maze_suite.cpp
  task_suite.cpp
  vec_env.cpp)
itorl_target_settings(itorl_envs)
target_link_libraries(itorl_envs PUBLIC itorl_core PRIVATE box2d::box2d)
