# Compile settings shared by every itorl target.

# itorl_target_settings(<target>): warnings on for our own code (not for third-party headers,
# which are included as SYSTEM by their imported targets).
function(itorl_target_settings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
                                           -Wold-style-cast -Wcast-align -Wunused -Woverloaded-virtual)
  target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
endfunction()
