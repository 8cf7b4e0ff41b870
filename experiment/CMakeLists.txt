# itorl_experiment [torch]: the run layer, the life of a run folder: the config schema, plugins,
# a run's demos and policy, train_run() (the library door), and the pictures a run draws.
add_library(itorl_experiment config_schema.cpp episode_pictures.cpp picture.cpp plugins.cpp
                             run_demos.cpp run_policy.cpp services.cpp train_run.cpp)
itorl_target_settings(itorl_experiment)
target_link_libraries(itorl_experiment PUBLIC itorl_algos itorl_envs itorl_core)
target_precompile_headers(itorl_experiment REUSE_FROM itorl_models)
