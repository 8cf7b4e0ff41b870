# libFuzzer targets (ITORL_FUZZ, clang only; tools/fuzz.sh configures, builds and runs them).
# Each links the library it fuzzes, built with -fsanitize=fuzzer-no-link,address,undefined.
function(itorl_fuzz_target name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

itorl_fuzz_target(fuzz_demo_file itorl_core)
itorl_fuzz_target(fuzz_config itorl_experiment)
itorl_fuzz_target(fuzz_study_file itorl_cli)
itorl_fuzz_target(fuzz_checkpoint itorl_algos ZLIB::ZLIB)
