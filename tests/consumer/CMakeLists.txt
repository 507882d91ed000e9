# A tiny project that uses an installed offnet through find_package (built by scripts/test.sh).
cmake_minimum_required(VERSION 3.20)
project(offnet_consumer CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(offnet REQUIRED)
add_executable(offnet_consumer main.cpp)
target_link_libraries(offnet_consumer PRIVATE offnet::offnet)
