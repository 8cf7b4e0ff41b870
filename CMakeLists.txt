cmake_minimum_required(VERSION 3.18)
project(itorl VERSION 0.3.0 LANGUAGES C CXX)  # C: FindHDF5 probes with a C compiler

# Release by default: every number this project reports is measured on an optimised build.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

# Shared libraries: one Registry for the executable and the plugins it loads (--plugin).
option(BUILD_SHARED_LIBS "Build the itorl libraries as shared libraries" ON)
option(ITORL_BUILD_TESTS "Build the GoogleTest suite" ON)
option(ITORL_BUILD_BENCHMARKS "Build itorl_bench (Google Benchmark)" ON)
# OFF: only the torch-free layers (core, envs) and their tests: the sanitizer build
# (tools/test.sh --sanitize), since Debian's libtorch is not built with ASan.
option(ITORL_WITH_TORCH "Build the torch layers (models, algos, the command line)" ON)
# The Python module (python/): built when pybind11 (pybind11-dev) and Python's headers
# (python3-dev) are found; tools/setup.sh installs them with python3-numpy and python3-pytest.
option(ITORL_WITH_PYTHON "Build the Python module itorl when pybind11 is found" ON)
option(ITORL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(ITORL_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
# libFuzzer targets in tests/fuzz/ (clang; tools/fuzz.sh): every itorl target instrumented for
# coverage and built with ASan and UBSan.
option(ITORL_FUZZ "Build the libFuzzer targets (clang)" OFF)
if(ITORL_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "ITORL_FUZZ needs clang (tools/fuzz.sh configures it)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
# Installed binaries find the installed libraries next to them.
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
set(CMAKE_INSTALL_RPATH_USE_LINK_PATH ON)  # and their dependencies (torch) where they were found
include(ItorlSettings)

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(box2d 2.4 REQUIRED)
find_package(cxxopts REQUIRED)
find_package(ZLIB REQUIRED)  # zlib1g-dev: checkpoints' CRC-32
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
pkg_check_modules(ISAL REQUIRED IMPORTED_TARGET libisal)  # libisal-dev: TensorBoard's CRC-32C
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode)  # libode-dev 0.16, double precision
# libmujoco-dev 2.2.2; its package names /usr/include/libqhull_r (libqhull-dev, in tools/setup.sh).
find_package(mujoco 2.2 REQUIRED)
if(ITORL_WITH_TORCH)
  find_package(Torch REQUIRED)
  # c10d's Gloo process group (algos/process_group.cpp) is in libtorch; its headers include
  # Gloo's.
  find_path(GLOO_INCLUDE_DIR gloo/config.h)
  # models/attention_kernel.cpp calls BLAS's sgemm_ directly, the BLAS torch itself runs on
  # (libblas.so.3: OpenBLAS through Debian's alternatives). libblas-dev has the link-time name.
  set(BLA_VENDOR Generic)
  find_package(BLAS)
  if(NOT BLAS_FOUND)
    message(FATAL_ERROR "BLAS is missing: install libblas-dev (tools/setup.sh does)")
  endif()
  if(NOT GLOO_INCLUDE_DIR)
    message(FATAL_ERROR "Gloo's headers are missing: install libgloo-dev (tools/setup.sh does)")
  endif()
endif()

add_subdirectory(core)
add_subdirectory(envs)
if(ITORL_WITH_TORCH)
  add_subdirectory(models)
  add_subdirectory(algos)
  add_subdirectory(experiment)
  add_subdirectory(tools)
endif()
# python/: itorl_gym (torch-free: the sanitizer build tests it too) and, with torch, pybind11 and
# Python's headers, the module.
add_subdirectory(python)

# cmake --install: headers under include/itorl/<layer>/, the libraries, the itorl executable and
# the CMake package (find_package(itorl), itorl_add_plugin()).
include(CMakePackageConfigHelpers)
if(ITORL_WITH_TORCH)  # the package is the whole framework
install(TARGETS itorl_core itorl_envs itorl_models itorl_algos itorl_experiment itorl_cli itorl
        EXPORT itorlTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
foreach(layer core envs models algos experiment)
  install(DIRECTORY ${layer}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/itorl/${layer}
          FILES_MATCHING PATTERN "*.h")
endforeach()
# The shipped data (the trained Pusher expert): core::data_file finds it here once installed.
install(DIRECTORY data/ DESTINATION ${CMAKE_INSTALL_DATADIR}/itorl)
install(EXPORT itorlTargets NAMESPACE itorl:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/itorl)
configure_package_config_file(cmake/itorlConfig.cmake.in
                              ${CMAKE_CURRENT_BINARY_DIR}/itorlConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/itorl)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/itorlConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/itorlConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/itorlConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/itorl)
endif()

if(ITORL_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(ITORL_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(ITORL_BUILD_BENCHMARKS AND ITORL_WITH_TORCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(benchmarks)
endif()
