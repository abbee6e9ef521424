# The extension module rayonet._rayonet over the public C++ API (include/rayonet/rayonet.hpp),
# built by scikit-build-core from the repository's pyproject.toml.
cmake_minimum_required(VERSION 3.21)
project(rayonet_python LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(nanobind CONFIG REQUIRED)

# An installed rayonet of this version (cmake --install build --prefix P; found through
# rayonet_DIR or CMAKE_PREFIX_PATH) saves compiling the library again; without one the
# library is built here from the source tree, its tests, tool and benchmarks left out.
find_package(rayonet ${SKBUILD_PROJECT_VERSION} EXACT CONFIG QUIET)
if(rayonet_FOUND)
  message(STATUS "rayonet: building against the installed library in ${rayonet_DIR}")
else()
  message(STATUS "rayonet: no installed rayonet ${SKBUILD_PROJECT_VERSION} found; building the library from the source tree")
  set(RAYONET_BUILD_TESTS OFF CACHE BOOL "" FORCE)
  set(RAYONET_MPI OFF CACHE BOOL "" FORCE)
  add_subdirectory("${CMAKE_CURRENT_SOURCE_DIR}/.." rayonet EXCLUDE_FROM_ALL)
endif()

nanobind_add_module(_rayonet NB_STATIC src/module.cpp)
target_link_libraries(_rayonet PRIVATE rayonet::rayonet)
install(TARGETS _rayonet LIBRARY DESTINATION rayonet COMPONENT python)
install(FILES "${CMAKE_CURRENT_SOURCE_DIR}/../models/rayonet-demo.safetensors" DESTINATION rayonet/models
        COMPONENT python)
