# Kernel benchmarks behind `rayonet bench kernels`. OpenBLAS is linked here, and only here,
# as the reference that our kernels are compared with; the model never calls it.
find_package(OpenBLAS CONFIG REQUIRED)
file(GLOB RAYONET_BENCH_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")
add_library(rayonet_bench STATIC ${RAYONET_BENCH_SOURCES})
target_include_directories(rayonet_bench PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/.." PRIVATE ${OpenBLAS_INCLUDE_DIRS})
target_link_libraries(rayonet_bench PUBLIC rayonet_lib PRIVATE ${OpenBLAS_LIBRARIES})
rayonet_set_warnings(rayonet_bench)
target_link_libraries(rayonet PRIVATE rayonet_bench)
