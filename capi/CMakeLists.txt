# Builds the C and C++ examples against libam.a through capi/cmake/am.cmake,
# the snippet a PX4 or ROS 2 package includes:
#   cmake -S capi -B build/capi && cmake --build build/capi
cmake_minimum_required(VERSION 3.16)
project(am_examples C CXX)
set(CMAKE_C_STANDARD 99)
set(CMAKE_CXX_STANDARD 17)
include(${CMAKE_CURRENT_LIST_DIR}/cmake/am.cmake)

add_executable(replay examples/replay.c)
target_compile_options(replay PRIVATE -Wall -Wextra -Werror)
target_link_libraries(replay PRIVATE am::am)

add_executable(replay_cpp examples/replay.cpp)
target_compile_options(replay_cpp PRIVATE -Wall -Wextra -Werror)
target_link_libraries(replay_cpp PRIVATE am::am)
