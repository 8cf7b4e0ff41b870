# itorl_bench: Google Benchmark micro-benchmarks (names scripts rely on: MazeStep, ManipStep,
# ReacherStep, PusherStep, SacUpdate,
# SacUpdatePaperBatch, Inference). torch runs on ITORL_THREADS threads (default 1).
add_executable(itorl_bench bench_attention.cpp bench_control.cpp bench_fused.cpp bench_manip.cpp bench_maze.cpp
                           bench_sac.cpp)
itorl_target_settings(itorl_bench)
target_link_libraries(itorl_bench PRIVATE itorl_algos itorl_envs benchmark::benchmark_main)
target_precompile_headers(itorl_bench PRIVATE <torch/torch.h>)  # its own: -fPIE, not the libraries' -fPIC

# itorl_profile: one SAC update's time by torch operator (torch's autograd profiler).
add_executable(itorl_profile profile_sac.cpp)
itorl_target_settings(itorl_profile)
target_link_libraries(itorl_profile PRIVATE itorl_algos)
target_precompile_headers(itorl_profile REUSE_FROM itorl_bench)

# itorl_track_floor: success of following each demo without learning (open-loop replay, and the
# nearest demo state's action), the floor beside every learned number. No torch.
add_executable(itorl_track_floor track_floor.cpp)
itorl_target_settings(itorl_track_floor)
target_link_libraries(itorl_track_floor PRIVATE itorl_envs cxxopts::cxxopts)
