# libFuzzer targets of rayonet's file readers (docs/RELIABILITY.md#fuzzing), configured instead
# of everything else when RAYONET_FUZZ is on: a small library of the reader sources and what
# they pull in, built with AddressSanitizer + UndefinedBehaviorSanitizer and libFuzzer's
# coverage, and one fuzz_<reader> executable per reader.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "RAYONET_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
endif()

find_package(OpenCL REQUIRED)  # headers only: runtime/error.hpp names cl_int
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(OpenMesh REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)

set(sanitizers -fsanitize=address,undefined -fno-sanitize-recover=undefined)
add_compile_options(-g -O1 -fno-omit-frame-pointer)

# Every reader of core/io/ (a new one there is picked up by the glob), the mesh reader, the
# config parsers and the dataset-object loader, with the few sources they call.
file(GLOB fuzz_io_sources CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/core/io/*.cpp")
add_library(rayonet_readers STATIC
  ${fuzz_io_sources}
  "${PROJECT_SOURCE_DIR}/core/geometry/mesh_io.cpp"
  "${PROJECT_SOURCE_DIR}/core/geometry/glb.cpp"
  "${PROJECT_SOURCE_DIR}/core/model/config.cpp"
  "${PROJECT_SOURCE_DIR}/core/train/train_config.cpp"
  "${PROJECT_SOURCE_DIR}/core/data/color_jitter.cpp"
  "${PROJECT_SOURCE_DIR}/core/data/dataset.cpp"
  "${PROJECT_SOURCE_DIR}/core/data/bits.cpp"
  "${PROJECT_SOURCE_DIR}/core/shape.cpp"
  "${PROJECT_SOURCE_DIR}/runtime/error.cpp"
  dataset_object.cpp)
target_include_directories(rayonet_readers PUBLIC "${PROJECT_SOURCE_DIR}" "${RAYONET_GENERATED_DIR}")
target_include_directories(rayonet_readers SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(rayonet_readers PUBLIC CL_TARGET_OPENCL_VERSION=120)
target_compile_options(rayonet_readers PUBLIC ${sanitizers} -fsanitize=fuzzer-no-link)
target_link_options(rayonet_readers PUBLIC ${sanitizers})
target_link_libraries(rayonet_readers PUBLIC OpenCL::OpenCL ${OpenCV_LIBS} OpenMeshCore Eigen3::Eigen
                                             nlohmann_json::nlohmann_json PkgConfig::LIBZIP)
rayonet_set_warnings(rayonet_readers)

# fuzz_<name> from fuzz_<name>.cpp (one LLVMFuzzerTestOneInput); its seeds are corpus/<name>/.
function(rayonet_fuzz_target name)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE rayonet_readers)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  rayonet_set_warnings(fuzz_${name})
endfunction()

rayonet_fuzz_target(safetensors)
rayonet_fuzz_target(npy)
rayonet_fuzz_target(npz)
rayonet_fuzz_target(image)
rayonet_fuzz_target(mesh)
rayonet_fuzz_target(train_config)
rayonet_fuzz_target(dataset_object)
rayonet_fuzz_target(torch_checkpoint)

# Writes the generated part of the seed corpora (fuzz/corpus/README.md).
add_executable(write_fuzz_corpus write_corpus.cpp)
target_link_libraries(write_fuzz_corpus PRIVATE rayonet_readers)
rayonet_set_warnings(write_fuzz_corpus)
