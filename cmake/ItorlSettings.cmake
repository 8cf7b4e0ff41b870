# Compile settings shared by every itorl target.

# itorl_target_settings(<target>): warnings on for our own code (not for third-party headers,
# which are included as SYSTEM by their imported targets).
function(itorl_target_settings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
                                           -Wold-style-cast -Wcast-align -Wunused -Woverloaded-virtual)
  target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                              $<INSTALL_INTERFACE:include/itorl>)
  # No <target>_EXPORTS define on the shared libraries (nothing uses it): a per-target define
  # would stop the torch libraries from sharing one precompiled header (REUSE_FROM).
  get_target_property(type ${target} TYPE)
  if(type STREQUAL "SHARED_LIBRARY")
    set_target_properties(${target} PROPERTIES DEFINE_SYMBOL "")
  endif()
endfunction()

