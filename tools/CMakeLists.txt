# itorl_cli: the subcommands (a library, so tests can call them); itorl: the executable.
add_library(itorl_cli commands.cpp study_file.cpp rank_launcher.cpp report.cpp study_report.cpp
                      study_runner.cpp train_commands.cpp eval_commands.cpp run_pictures.cpp)
itorl_target_settings(itorl_cli)
target_link_libraries(itorl_cli PUBLIC itorl_experiment itorl_algos itorl_envs itorl_core
                          PRIVATE cxxopts::cxxopts)
target_precompile_headers(itorl_cli REUSE_FROM itorl_models)

add_executable(itorl main.cpp)
itorl_target_settings(itorl)
target_link_libraries(itorl PRIVATE itorl_cli)
