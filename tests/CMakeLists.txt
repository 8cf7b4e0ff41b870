# One test executable per unit; ctest runs each (gtest_discover_tests lists every case).
include(GoogleTest)

# itorl_test(path libs...): the test tests/<path>.cpp, target named after the file (a domain's
# tests live in its folder, tests/<domain>/, as the domain does in envs/<domain>/).
function(itorl_test path)
  get_filename_component(name ${path} NAME)
  add_executable(${name} ${path}.cpp test_support.cpp)
  itorl_target_settings(${name})
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main)
  if(ITORL_WITH_TORCH)
    target_compile_definitions(${name} PRIVATE ITORL_EXE="$<TARGET_FILE:itorl>" ITORL_WITH_TORCH=1)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

itorl_test(test_rng itorl_core)
itorl_test(test_demo_file itorl_core ${HDF5_C_LIBRARIES})
target_include_directories(test_demo_file SYSTEM PRIVATE ${HDF5_C_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS})
itorl_test(test_canvas itorl_core PkgConfig::CAIRO)
itorl_test(test_metrics itorl_core)
itorl_test(test_curve itorl_core)
itorl_test(test_demo_recorder itorl_core)
itorl_test(test_line_plot itorl_core PkgConfig::CAIRO)
itorl_test(test_thread_pool itorl_core)
itorl_test(test_data_files itorl_core)
itorl_test(test_atomic_file itorl_core)
itorl_test(test_json_text itorl_core)
itorl_test(test_gym_env itorl_gym)
itorl_test(test_fatal_signal itorl_core)
itorl_test(test_tfevents itorl_core PkgConfig::CAIRO)
itorl_test(maze/test_maze_layout itorl_envs)
itorl_test(maze/test_maze_env itorl_envs)
itorl_test(maze/test_maze_obstacles itorl_envs)
itorl_test(maze/test_task_suite itorl_envs)
itorl_test(manip/test_manip_physics itorl_envs)
itorl_test(manip/test_manip_suite itorl_envs)
itorl_test(control/test_control_env itorl_envs)
itorl_test(control/test_policy_expert itorl_envs)
itorl_test(test_vec_env itorl_envs)
itorl_test(test_registry itorl_envs)
if(ITORL_WITH_TORCH)
  itorl_test(test_env_conformance itorl_envs itorl_algos)  # and control/pusher's expert loader
else()
  itorl_test(test_env_conformance itorl_envs)  # control/pusher skipped: no expert loader
endif()

# Everything below needs torch (the sanitizer build, ITORL_WITH_TORCH OFF, stops here).
if(NOT ITORL_WITH_TORCH)
  return()
endif()
itorl_test(test_config itorl_experiment)
itorl_test(control/test_shipped_expert itorl_envs itorl_algos)
itorl_test(test_cli itorl_cli)
add_dependencies(test_cli itorl)
target_compile_definitions(test_cli PRIVATE ITORL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
itorl_test(test_full_disk itorl_cli)
add_dependencies(test_full_disk itorl)
itorl_test(test_methods itorl_cli)
add_dependencies(test_methods itorl)
target_compile_definitions(test_methods PRIVATE ITORL_CORE_LIB="$<TARGET_FILE:itorl_core>")
itorl_test(test_suite itorl_cli)
add_dependencies(test_suite itorl)
target_compile_definitions(test_suite PRIVATE ITORL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# torch tests: one precompiled torch header, built with the first and reused by the others
# (executables compile with -fPIE, libraries with -fPIC: they cannot share one).
itorl_test(test_da_networks itorl_algos itorl_cli)
target_precompile_headers(test_da_networks PRIVATE <torch/torch.h>)
foreach(t test_action_bounds test_attention_kernel test_flop_counter test_fused_layers test_baseline_networks test_bc test_critic_ensemble
          test_checkpoint test_collector test_demo_sampler test_evaluator test_flat_parameters test_imitator_reward test_policy_file
          test_replay test_sac test_track
          test_trainer test_best_policy test_imitator)
  itorl_test(${t} itorl_algos itorl_cli)
  target_precompile_headers(${t} REUSE_FROM test_da_networks)
endforeach()
# The run layer's door, linked against that layer alone (not the command line above it).
itorl_test(test_train_run itorl_experiment)
target_precompile_headers(test_train_run REUSE_FROM test_da_networks)
target_compile_definitions(test_baseline_networks PRIVATE ITORL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The fuzzers' findings replayed through their entry points (tests/fuzz/*.cpp, compiled here
# with gcc and without libFuzzer).
itorl_test(test_fuzz_regressions itorl_algos itorl_cli ZLIB::ZLIB)
target_precompile_headers(test_fuzz_regressions REUSE_FROM test_da_networks)
target_compile_definitions(test_fuzz_regressions PRIVATE ITORL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_policy_file itorl)  # it trains and exports through the executable
add_dependencies(test_best_policy itorl)  # it trains and evaluates through the executable

# The plugin path end to end: cmake --install, find_package(itorl) from examples/, --plugin.
add_test(NAME Plugin.BuildsAgainstTheInstalledPackageLoadsAndTrains
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_plugin.sh ${PROJECT_SOURCE_DIR}
                 ${PROJECT_BINARY_DIR})
set_tests_properties(Plugin.BuildsAgainstTheInstalledPackageLoadsAndTrains PROPERTIES TIMEOUT 900)
add_test(NAME Plugin.DomainBuildsAgainstTheInstalledPackageChecksTrainsAndRenders
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_domain_plugin.sh ${PROJECT_SOURCE_DIR}
                 ${PROJECT_BINARY_DIR})
set_tests_properties(Plugin.DomainBuildsAgainstTheInstalledPackageChecksTrainsAndRenders
                     PROPERTIES TIMEOUT 900)

# The embedding API end to end: examples/deploy built against the installed package.
add_test(NAME Deploy.BuildsAgainstTheInstalledPackageAndReproducesItorlEval
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_deploy.sh ${PROJECT_SOURCE_DIR}
                 ${PROJECT_BINARY_DIR})
set_tests_properties(Deploy.BuildsAgainstTheInstalledPackageAndReproducesItorlEval
                     PROPERTIES TIMEOUT 900)

# Data-parallel ranks: each test runs as two processes on loopback (c10d Gloo).
itorl_test(test_distributed itorl_algos itorl_cli)
target_precompile_headers(test_distributed REUSE_FROM test_da_networks)

# tools/kill_test.sh, short: three SIGKILLs of a training (the script's own checks; N = 30 is
# the benchmark in benchmarks/RESULTS.md).
add_test(NAME KillTest.ThreeSigkillsOfATrainingLoseNothing
         COMMAND bash ${PROJECT_SOURCE_DIR}/tools/kill_test.sh 3 ${PROJECT_BINARY_DIR} 7)
set_tests_properties(KillTest.ThreeSigkillsOfATrainingLoseNothing PROPERTIES TIMEOUT 600)

# A run at preset tiny, nothing else set: about a minute, an honest ETA. Alone on the machine,
# so the rate it measures is its own.
add_test(NAME RunSize.TinyTrainsInAboutAMinuteWithAnEtaWithin30PercentOfTheTruth
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_run_size.sh $<TARGET_FILE:itorl>)
set_tests_properties(RunSize.TinyTrainsInAboutAMinuteWithAnEtaWithin30PercentOfTheTruth
                     PROPERTIES RUN_SERIAL TRUE TIMEOUT 600)

# TensorBoard's event stream read back by an independent reader (Python protobuf and crc32c).
add_test(NAME TensorBoard.AKilledAndResumedRunsStreamReadsBackWholeAndEqualsItsMetrics
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_tensorboard.sh $<TARGET_FILE:itorl>
                 ${PROJECT_SOURCE_DIR})
set_tests_properties(TensorBoard.AKilledAndResumedRunsStreamReadsBackWholeAndEqualsItsMetrics
                     PROPERTIES SKIP_RETURN_CODE 77)

# itorl report: the page's own checks, then a real browser (skipped without Chromium).
add_test(NAME Report.ARunPageIsSelfContainedAndItsTableIsFinalJson
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_report.sh page $<TARGET_FILE:itorl>
                 ${PROJECT_SOURCE_DIR})
add_test(NAME Report.AStudyPageIsTableCsvWithThePapersValuesAndLinksEveryRunsPage
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_report.sh study $<TARGET_FILE:itorl>
                 ${PROJECT_SOURCE_DIR})
add_test(NAME Report.HeadlessChromiumRendersTheRunAndStudyPages
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_report.sh browser $<TARGET_FILE:itorl>
                 ${PROJECT_SOURCE_DIR})
set_tests_properties(Report.HeadlessChromiumRendersTheRunAndStudyPages
                     PROPERTIES SKIP_RETURN_CODE 77)

# The Python module (python/), tested from Python with pytest: the Gymnasium-style contract of
# every suite, batched equal to single stepping, demo files, the imitator, a short training.
if(TARGET _itorl)
  add_test(NAME Python.TheModulesEnvsDemosImitatorAndTrainingPassPytest
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(Python.TheModulesEnvsDemosImitatorAndTrainingPassPytest PROPERTIES
                       ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;OMP_NUM_THREADS=1"
                       TIMEOUT 900)
endif()
