# itorl_algos [torch]: SAC, the imitator reward, replay, the trainer, the evaluator.
add_library(itorl_algos bc.cpp checkpoint.cpp collector.cpp demo_sampler.cpp evaluator.cpp flat_parameters.cpp imitator_reward.cpp methods.cpp
                        imitator.cpp policy.cpp policy_file.cpp process_group.cpp replay.cpp run_expert.cpp run_networks.cpp sac.cpp
                        trainer.cpp trainer_checkpoint.cpp trainer_record.cpp)
itorl_target_settings(itorl_algos)
target_link_libraries(itorl_algos PUBLIC itorl_models itorl_envs itorl_core PRIVATE ZLIB::ZLIB)  # checkpoint CRC-32
target_precompile_headers(itorl_algos REUSE_FROM itorl_models)
