# A domain built outside the itorl tree, against the installed package. It neither includes nor
# links torch (find_package(itorl) still finds Torch, for the package's other targets):
#
#   cmake --install build --prefix /tmp/itorl
#   cmake -S examples/point_reach_plugin -B /tmp/point_reach -DCMAKE_PREFIX_PATH=/tmp/itorl
#   cmake --build /tmp/point_reach
#   itorl check --plugin /tmp/point_reach/libpoint_reach.so
#   itorl train --plugin /tmp/point_reach/libpoint_reach.so --set suite.name=point_reach/single \
#       --set suite.preset=tiny --run runs/point_reach
cmake_minimum_required(VERSION 3.18)
project(point_reach_plugin LANGUAGES C CXX)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
find_package(itorl REQUIRED)
itorl_add_domain_plugin(point_reach point_reach.cpp)
