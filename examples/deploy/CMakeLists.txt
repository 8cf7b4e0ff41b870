# A trained imitator deployed by a program of one's own, built against the installed package:
#
#   cmake --install build --prefix /tmp/itorl
#   cmake -S examples/deploy -B /tmp/deploy -DCMAKE_PREFIX_PATH=/tmp/itorl
#   cmake --build /tmp/deploy
#   /tmp/deploy/deploy runs/quickstart new_demos.h5 --split new_demo
cmake_minimum_required(VERSION 3.18)
project(deploy LANGUAGES C CXX)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
find_package(itorl REQUIRED)
add_executable(deploy deploy.cpp)
set_target_properties(deploy PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)
target_link_libraries(deploy PRIVATE itorl::itorl_algos)
