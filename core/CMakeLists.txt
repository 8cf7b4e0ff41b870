# itorl_core: configuration, randomness, errors, demos and their HDF5 files, drawing, metrics,
# progress, TensorBoard event files. No torch here (ARCHITECTURE.md).
add_library(itorl_core
  allocator.cpp
  atomic_file.cpp
  canvas.cpp
  config.cpp
  curve.cpp
  data_files.cpp
  demo.cpp
  demo_recorder.cpp
  demo_file.cpp
  error.cpp
  fatal_signal.cpp
  failpoint.cpp
  file_lock.cpp
  json_text.cpp
  line_plot.cpp
  metrics.cpp
  plugin.cpp
  progress.cpp
  rng.cpp
  tfevents.cpp
  thread_pool.cpp)
itorl_target_settings(itorl_core)
target_include_directories(itorl_core SYSTEM PRIVATE ${HDF5_C_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS})
target_link_libraries(itorl_core
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads ${CMAKE_DL_LIBS}
  PRIVATE ${HDF5_C_LIBRARIES} PkgConfig::CAIRO PkgConfig::ISAL)
target_compile_definitions(itorl_core PRIVATE ${HDF5_C_DEFINITIONS})
# Where the shipped data (data/) is found: the source tree, then the installed share/itorl.
set_source_files_properties(data_files.cpp PROPERTIES COMPILE_DEFINITIONS
  "ITORL_SOURCE_DATA_DIR=\"${PROJECT_SOURCE_DIR}/data\";ITORL_INSTALL_DATA_DIR=\"${CMAKE_INSTALL_FULL_DATADIR}/itorl\"")
