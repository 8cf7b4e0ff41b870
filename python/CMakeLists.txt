# The Python module `itorl` (issue 49): the package python/itorl/ with the extension _itorl.
# build/python is importable as it is (PYTHONPATH=build/python); `cmake --install` puts the
# package under <prefix>/lib/python3/dist-packages/itorl, finding the itorl libraries in
# <prefix>/lib.

# itorl_gym: a suite's env with Gymnasium's episode contract and the batched vector env. No
# Python and no torch: the benchmark steps it from C++ as the module does from Python.
add_library(itorl_gym gym_env.cpp)
itorl_target_settings(itorl_gym)
target_link_libraries(itorl_gym PUBLIC itorl_envs itorl_core)

# The module: with torch (the imitator, training) and ITORL_WITH_PYTHON, where pybind11-dev and
# python3-dev are found.
if(NOT ITORL_WITH_TORCH OR NOT ITORL_WITH_PYTHON)
  return()
endif()
# Debian's python3 (where python3-numpy and python3-pytest install), not an interpreter that
# comes first on PATH (pyenv's); -DPython_EXECUTABLE=... chooses another.
if(NOT Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(Python COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.6 CONFIG QUIET)
if(NOT (Python_FOUND AND pybind11_FOUND))
  message(STATUS "itorl: no Python module (install pybind11-dev and python3-dev: tools/setup.sh)")
  return()
endif()
message(STATUS "itorl: the Python module for ${Python_EXECUTABLE} (pybind11 ${pybind11_VERSION})")
set(Python_EXECUTABLE ${Python_EXECUTABLE} PARENT_SCOPE)  # tests/ runs pytest with it

pybind11_add_module(_itorl module.cpp)
# pybind11's and Python's headers are not ours: no project warnings on this file.
target_include_directories(_itorl PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(_itorl PRIVATE itorl_gym itorl_experiment itorl_algos)
set(itorl_python_dir ${CMAKE_BINARY_DIR}/python/itorl)
set_target_properties(_itorl PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${itorl_python_dir}
                                        INSTALL_RPATH "$ORIGIN/../../../../${CMAKE_INSTALL_LIBDIR}")
# The package's Python files beside the module, copied again when they change.
foreach(file __init__.py spaces.py)
  configure_file(itorl/${file} ${itorl_python_dir}/${file} COPYONLY)
endforeach()

set(ITORL_PYTHON_INSTALL_DIR lib/python3/dist-packages
    CACHE STRING "Where `cmake --install` puts the Python package itorl, under the prefix")
install(TARGETS itorl_gym LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS _itorl LIBRARY DESTINATION ${ITORL_PYTHON_INSTALL_DIR}/itorl)
install(FILES itorl/__init__.py itorl/spaces.py DESTINATION ${ITORL_PYTHON_INSTALL_DIR}/itorl)
