# A project outside rayonet that uses an installed rayonet:
#   cmake --install build --prefix /opt/rayonet
#   cmake -B build-example -S examples/reconstruct_image -DCMAKE_PREFIX_PATH=/opt/rayonet
#   cmake --build build-example
cmake_minimum_required(VERSION 3.21)
project(reconstruct_image LANGUAGES CXX)

find_package(rayonet REQUIRED)

add_executable(reconstruct_image main.cpp)
target_link_libraries(reconstruct_image PRIVATE rayonet::rayonet)
