# itorl_bench: Google Benchmark micro-benchmarks (names scripts rely on: MazeStep, ...).
add_executable(itorl_bench bench_maze.cpp)
itorl_target_settings(itorl_bench)
target_link_libraries(itorl_bench PRIVATE itorl_envs benchmark::benchmark)
