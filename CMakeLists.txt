cmake_minimum_required(VERSION 3.21)
project(rayonet VERSION 0.1.0 DESCRIPTION "Ray-ONet single-image 3D reconstruction on any OpenCL device" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(RAYONET_WERROR "Treat compiler warnings as errors" OFF)
option(RAYONET_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(RAYONET_BUILD_TESTS "Build the test suite" ON)
option(RAYONET_MPI "Data-parallel training on MPI (mpirun -np N rayonet train); needs an MPI (libopenmpi-dev)" ON)
option(RAYONET_FUZZ "Build only the libFuzzer targets of the file readers (fuzz/; needs clang)" OFF)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(Warnings)
include(Sanitizers)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/lib")

# The version header, which the readers need too (the glb writer names the version).
set(RAYONET_GENERATED_DIR "${CMAKE_BINARY_DIR}/generated")
configure_file(cmake/version.hpp.in "${RAYONET_GENERATED_DIR}/rayonet/version.hpp" @ONLY)

# The fuzz build is the readers and their fuzz targets only, so it stays small (CI builds it).
if(RAYONET_FUZZ)
  add_subdirectory(fuzz)
  return()
endif()

find_package(OpenCL REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
# MPI (core/train/distributed.cpp only): used when found and RAYONET_MPI is on; without it
# rayonet trains in one process and says so when launched by mpirun with several ranks.
set(RAYONET_WITH_MPI OFF)
if(RAYONET_MPI)
  enable_language(C)  # FindMPI checks its C component with the C compiler
  find_package(MPI COMPONENTS C)
  if(MPI_C_FOUND)
    set(RAYONET_WITH_MPI ON)
  else()
    message(STATUS "rayonet: no MPI found; building without data-parallel training (install libopenmpi-dev)")
  endif()
endif()
message(STATUS "rayonet: MPI data parallelism ${RAYONET_WITH_MPI}")
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(OpenMesh REQUIRED)
# libzip reads .npz archives (core/io/npz.cpp only).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
# nanoflann (header-only k-d tree): its CMake package where installed, else the bare header.
find_package(nanoflann CONFIG QUIET)
if(NOT TARGET nanoflann::nanoflann)
  find_path(NANOFLANN_INCLUDE_DIR nanoflann.hpp REQUIRED)
  add_library(nanoflann::nanoflann INTERFACE IMPORTED)
  target_include_directories(nanoflann::nanoflann INTERFACE "${NANOFLANN_INCLUDE_DIR}")
endif()

# Generated files: the embedded kernel sources (the version header is made above), with the
# kernels/*.h headers they share with the host.
file(GLOB RAYONET_KERNEL_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/kernels/*.cl"
     "${CMAKE_CURRENT_SOURCE_DIR}/kernels/*.h")
list(SORT RAYONET_KERNEL_SOURCES)
string(REPLACE ";" "|" kernel_list "${RAYONET_KERNEL_SOURCES}")
set(embedded_cpp "${RAYONET_GENERATED_DIR}/kernel_sources_embedded.cpp")
add_custom_command(
  OUTPUT "${embedded_cpp}"
  COMMAND "${CMAKE_COMMAND}" "-DOUTPUT=${embedded_cpp}" "-DSOURCES=${kernel_list}"
          -P "${CMAKE_CURRENT_SOURCE_DIR}/cmake/EmbedKernels.cmake"
  DEPENDS ${RAYONET_KERNEL_SOURCES} "${CMAKE_CURRENT_SOURCE_DIR}/cmake/EmbedKernels.cmake"
  COMMENT "Embedding ${CMAKE_CURRENT_SOURCE_DIR}/kernels/*.cl and *.h"
  VERBATIM)

# The library: everything tools, tests and outside users link.
file(GLOB_RECURSE RAYONET_LIB_SOURCES CONFIGURE_DEPENDS
  "${CMAKE_CURRENT_SOURCE_DIR}/runtime/*.cpp" "${CMAKE_CURRENT_SOURCE_DIR}/core/*.cpp")
add_library(rayonet_lib STATIC ${RAYONET_LIB_SOURCES} "${embedded_cpp}")
add_library(rayonet::rayonet ALIAS rayonet_lib)
set_target_properties(rayonet_lib PROPERTIES OUTPUT_NAME rayonet EXPORT_NAME rayonet POSITION_INDEPENDENT_CODE ON)
# include/ holds the public API; the rest (BUILD_INTERFACE) is for the tool, tests and benchmarks
# only, so the installed package exports none of it (cmake/Install.cmake).
target_include_directories(rayonet_lib PUBLIC
  "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>"
  "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>"
  "$<BUILD_INTERFACE:${RAYONET_GENERATED_DIR}>")
target_compile_definitions(rayonet_lib PUBLIC "$<BUILD_INTERFACE:CL_TARGET_OPENCL_VERSION=120>")
target_link_libraries(rayonet_lib PUBLIC OpenCL::OpenCL Threads::Threads ${OpenCV_LIBS} OpenMeshCore
                                         "$<BUILD_INTERFACE:Eigen3::Eigen>" "$<BUILD_INTERFACE:nlohmann_json::nlohmann_json>")
target_include_directories(rayonet_lib SYSTEM PUBLIC "$<BUILD_INTERFACE:${OpenCV_INCLUDE_DIRS}>")
# nanoflann is header-only and used inside core/geometry/nearest.cpp only: not needed by users.
target_link_libraries(rayonet_lib PRIVATE "$<BUILD_INTERFACE:nanoflann::nanoflann>")
target_link_libraries(rayonet_lib PRIVATE PkgConfig::LIBZIP)
if(RAYONET_WITH_MPI)
  # The library files and include folders rather than the MPI::MPI_C target, so that the
  # installed package (a static library) needs no FindMPI, and so no C language, in users'
  # projects: its link interface names libmpi itself.
  # Only distributed.cpp sees MPI's headers.
  target_link_libraries(rayonet_lib PRIVATE ${MPI_C_LIBRARIES})
  set_source_files_properties("${CMAKE_CURRENT_SOURCE_DIR}/core/train/distributed.cpp" PROPERTIES
                              COMPILE_DEFINITIONS RAYONET_WITH_MPI=1 INCLUDE_DIRECTORIES "${MPI_C_INCLUDE_DIRS}")
endif()
# The bundled model's lookup (core/api/default_model.cpp) falls back on the install prefix's
# and the source tree's models folders, for installed and build-tree runs.
include(GNUInstallDirs)
set_source_files_properties("${CMAKE_CURRENT_SOURCE_DIR}/core/api/default_model.cpp" PROPERTIES COMPILE_DEFINITIONS
  "RAYONET_INSTALL_MODEL_DIR=\"${CMAKE_INSTALL_FULL_DATADIR}/rayonet/models\";RAYONET_SOURCE_MODEL_DIR=\"${CMAKE_CURRENT_SOURCE_DIR}/models\"")
rayonet_set_warnings(rayonet_lib)

# The command line tool.
file(GLOB RAYONET_TOOL_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/tools/*.cpp")
add_executable(rayonet ${RAYONET_TOOL_SOURCES})
target_link_libraries(rayonet PRIVATE rayonet_lib CLI11::CLI11 nlohmann_json::nlohmann_json)
rayonet_set_warnings(rayonet)
rayonet_sanitizer_defaults(rayonet)

include(Install)

if(RAYONET_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
add_subdirectory(bench)
