# An architecture built outside the itorl tree, against the installed package:
#
#   cmake --install build --prefix /tmp/itorl
#   cmake -S examples/mean_pool_plugin -B /tmp/mean_pool -DCMAKE_PREFIX_PATH=/tmp/itorl
#   cmake --build /tmp/mean_pool
#   itorl train --plugin /tmp/mean_pool/libmean_pool.so --set actor.arch=mean_pool \
#       --set critic.arch=mean_pool --set suite.preset=small --run runs/mean_pool
cmake_minimum_required(VERSION 3.18)
project(mean_pool_plugin LANGUAGES C CXX)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
find_package(itorl REQUIRED)
itorl_add_plugin(mean_pool mean_pool.cpp)
