# itorl_models [torch]: DemoBatch, the Actor/Critic interfaces, the DA networks, the registry.
add_library(itorl_models attention_kernel.cpp baseline_networks.cpp da_networks.cpp demo_batch.cpp ensemble_layers.cpp flop_counter.cpp fused_layers.cpp layers.cpp mlp_networks.cpp networks.cpp registry.cpp)
itorl_target_settings(itorl_models)
# Installed, the package links torch through find_dependency(Torch), not this machine's paths.
target_link_libraries(itorl_models PUBLIC itorl_core "$<BUILD_INTERFACE:${TORCH_LIBRARIES}>"
                                          "$<INSTALL_INTERFACE:torch>")
target_link_libraries(itorl_models PRIVATE BLAS::BLAS)
# torch/torch.h costs ~15 s per file to parse on this machine: precompile it once.
target_precompile_headers(itorl_models PRIVATE <torch/torch.h>)
