find_package(GTest REQUIRED)
include(GoogleTest)

# Every tests/**/*.cpp goes into one binary; ctest runs each test in its own process.
file(GLOB_RECURSE RAYONET_TEST_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")
list(FILTER RAYONET_TEST_SOURCES EXCLUDE REGEX "/tests/(mpi|faults)/")  # their own binaries, below
add_executable(rayonet_tests ${RAYONET_TEST_SOURCES})
target_link_libraries(rayonet_tests PRIVATE rayonet_lib GTest::gtest GTest::gtest_main)
target_include_directories(rayonet_tests PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/..")
target_compile_definitions(rayonet_tests PRIVATE RAYONET_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                                                 "RAYONET_TOOL=\"$<TARGET_FILE:rayonet>\"")
add_dependencies(rayonet_tests rayonet)  # the build-worker tests run the tool
rayonet_set_warnings(rayonet_tests)

# Writable caches inside the build tree: PoCL cannot enumerate devices without one. rayonet
# points POCL_CACHE_DIR at $RAYONET_CACHE_DIR/pocl when it is unset. (One variable only:
# gtest_discover_tests splits a list-valued ENVIRONMENT into separate properties.)
set(RAYONET_TEST_ENV "RAYONET_CACHE_DIR=${CMAKE_BINARY_DIR}/test-cache")
file(MAKE_DIRECTORY "${CMAKE_BINARY_DIR}/test-cache")
rayonet_sanitizer_defaults(rayonet_tests)

gtest_discover_tests(rayonet_tests
  DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "${RAYONET_TEST_ENV}" TIMEOUT 600)

# The command line tool, as a user runs it.
add_test(NAME cli.version COMMAND rayonet --version)
set_tests_properties(cli.version PROPERTIES PASS_REGULAR_EXPRESSION "rayonet [0-9]+\\.[0-9]+\\.[0-9]+")
add_test(NAME cli.devices_json COMMAND sh -c "$<TARGET_FILE:rayonet> devices --json | python3 -m json.tool > /dev/null")
add_test(NAME cli.devices_bad_selector COMMAND rayonet devices)
set_tests_properties(cli.devices_bad_selector PROPERTIES
  PASS_REGULAR_EXPRESSION "no OpenCL device matches RAYONET_DEVICE 'nosuch'.*\\[0\\]")
add_test(NAME cli.devices_bad_selector_exit COMMAND rayonet devices --device nosuch)
set_tests_properties(cli.devices_bad_selector_exit PROPERTIES WILL_FAIL TRUE)
add_test(NAME cli.selftest COMMAND rayonet selftest)
add_test(NAME cli.bench_model_quick COMMAND sh -c "$<TARGET_FILE:rayonet> bench model --quick --skip-stats --json | python3 -m json.tool > /dev/null")
# bench kernels --quick: the tool's JSON, with the device's measured FMA peak in it.
add_test(NAME cli.bench_kernels_quick COMMAND sh -c "$<TARGET_FILE:rayonet> bench kernels --quick --json | python3 -c 'import json, sys; d = json.load(sys.stdin); assert d[\"fma_peak_gflops\"] > 0 and d[\"results\"], d'")
# --image: the forward runs that image, not the random one, so the share of zeros skipped
# (which depends on the activations) must change.
add_test(NAME cli.bench_model_image
         COMMAND sh -c [=[
           random=$("$1" bench model --quick --cases forward --skip-stats | grep "skipped as zeros") &&
           image=$("$1" bench model --quick --cases forward --skip-stats --image "$2" | grep "skipped as zeros") &&
           echo "random: $random" && echo "image: $image" && test "$random" != "$image"]=]
         sh $<TARGET_FILE:rayonet> ${PROJECT_SOURCE_DIR}/examples/images/chair.png)
# bench/ab_compare.py (in a git checkout, which it reads REV from): this build against HEAD's
# kernels for one round of bench model --quick; its table must have the forward's row.
if(EXISTS "${PROJECT_SOURCE_DIR}/.git")
  add_test(NAME bench.ab_compare_quick
           COMMAND python3 ${PROJECT_SOURCE_DIR}/bench/ab_compare.py --old-kernels HEAD --rounds 1
                   --new-bin $<TARGET_FILE:rayonet> --work ${CMAKE_CURRENT_BINARY_DIR}/ab_compare
                   -- bench model --quick --cases forward)
  set_tests_properties(bench.ab_compare_quick PROPERTIES ENVIRONMENT "${RAYONET_TEST_ENV}"
                       PASS_REGULAR_EXPRESSION "model forward +[0-9.]+ +[0-9.]+ +[0-9.]+ +[0-9.]+-[0-9.]+")
endif()
set_tests_properties(cli.version cli.devices_json cli.devices_bad_selector cli.devices_bad_selector_exit cli.selftest
                     cli.bench_model_quick cli.bench_kernels_quick cli.bench_model_image
  PROPERTIES ENVIRONMENT "${RAYONET_TEST_ENV}")
set_property(TEST cli.devices_bad_selector APPEND PROPERTY ENVIRONMENT "RAYONET_DEVICE=nosuch")

# `rayonet import` of the authors' checkpoint layout in the legacy format (PyTorch 1.4), at the
# tiny config (ModelConfig::tiny()) the fixture was written with.
add_test(NAME cli.import_torch_checkpoint
  COMMAND $<TARGET_FILE:rayonet> import "${CMAKE_SOURCE_DIR}/tests/fixtures/torch/tiny_occnet_legacy.pt"
          --config "${CMAKE_SOURCE_DIR}/tests/fixtures/torch/tiny_config.json"
          -o "${CMAKE_BINARY_DIR}/imported_tiny_occnet.safetensors")
set_tests_properties(cli.import_torch_checkpoint PROPERTIES ENVIRONMENT "${RAYONET_TEST_ENV}"
  PASS_REGULAR_EXPRESSION "tiny_occnet_legacy.pt -> .*imported_tiny_occnet.safetensors: 180 tensors")

# The first run on a fresh cache says it compiles the kernels; the second says nothing.
add_test(NAME cli.first_run_compile_notice
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/runtime/test_first_run.sh" $<TARGET_FILE:rayonet>)

# `rayonet import --encoder-init` on a committed torchvision-layout state dict that PyTorch wrote.
add_test(NAME converter.torchvision_resnet18
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/reference/test_converter.sh" "${CMAKE_SOURCE_DIR}" $<TARGET_FILE:rayonet>
          $<TARGET_FILE:rayonet_tests>)
set_tests_properties(converter.torchvision_resnet18 PROPERTIES ENVIRONMENT "${RAYONET_TEST_ENV}")

# rayonet reconstruct -o X.glb read back by pygltflib, an independent glTF reader
# (RAYONET_PYTHON=/path/to/python with pygltflib; .ci/run makes one), skipped without it.
add_test(NAME cli.glb_independent_reader
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/reference/test_glb_reader.sh" $<TARGET_FILE:rayonet> "${CMAKE_SOURCE_DIR}")
set_tests_properties(cli.glb_independent_reader PROPERTIES SKIP_RETURN_CODE 77 ENVIRONMENT "${RAYONET_TEST_ENV}")

# cmake --install, then examples/reconstruct_image built against the installed package and
# run. Not in the sanitizer build: its installed library is instrumented, and an outside
# project does not get rayonet's -fsanitize flags, so it could not link; the Release build
# covers installation.
if(NOT RAYONET_SANITIZE)
  add_test(NAME install.find_package
    COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/test_install.sh" "${CMAKE_COMMAND}" "${CMAKE_BINARY_DIR}"
            "${CMAKE_SOURCE_DIR}" "${CMAKE_CXX_COMPILER}")
  set_tests_properties(install.find_package PROPERTIES ENVIRONMENT "${RAYONET_TEST_ENV}" TIMEOUT 300)
endif()

# .ci/ctest_lsan_retry.sh (the sanitizer stage's ctest) on small projects that fail on purpose.
add_test(NAME ci.lsan_retry
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/ci/test_lsan_retry.sh" "${CMAKE_SOURCE_DIR}/.ci/ctest_lsan_retry.sh")

# ShapeNet's protocol end to end on tests/fixtures/shapenet_tiny: prepare --onet, train, eval --onet.
add_test(NAME cli.shapenet_end_to_end
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/data/test_shapenet_cli.sh" $<TARGET_FILE:rayonet> "${CMAKE_SOURCE_DIR}")
set_tests_properties(cli.shapenet_end_to_end PROPERTIES ENVIRONMENT "${RAYONET_TEST_ENV}" TIMEOUT 600)

# Data-parallel training (tests/mpi): the sharded batch stream, and `rayonet train` under
# `mpirun -np 2` against one process, a killed rank and a hung one (those skip themselves when
# rayonet was built without MPI). A binary of its own: it runs the tool, and needs its path.
# Not in the sanitizer build (Open MPI's own allocations would fail the leak checker in the
# ranks); the Release build runs it.
if(NOT RAYONET_SANITIZE)
  add_executable(rayonet_mpi_tests "${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_distributed.cpp")
  target_link_libraries(rayonet_mpi_tests PRIVATE rayonet_lib GTest::gtest GTest::gtest_main)
  target_include_directories(rayonet_mpi_tests PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/..")
  target_compile_definitions(rayonet_mpi_tests PRIVATE "RAYONET_TOOL=\"$<TARGET_FILE:rayonet>\"")
  if(RAYONET_WITH_MPI AND MPIEXEC_EXECUTABLE)
    target_compile_definitions(rayonet_mpi_tests PRIVATE "RAYONET_MPIEXEC=\"${MPIEXEC_EXECUTABLE}\"")
  endif()
  add_dependencies(rayonet_mpi_tests rayonet)
  rayonet_set_warnings(rayonet_mpi_tests)
  gtest_discover_tests(rayonet_mpi_tests
    TEST_PREFIX "mpi."
    DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "${RAYONET_TEST_ENV}" TIMEOUT 300)
endif()

# Faults in training (tests/faults): `rayonet train` killed at random moments and resumed, a
# checkpoint write past a file size limit, a corrupt checkpoint on --resume. A binary of its own:
# it runs the tool, and needs its path. Not in the sanitizer build (ten killed and resumed runs
# would take most of its time budget); the Release build runs it.
if(NOT RAYONET_SANITIZE)
  add_executable(rayonet_fault_tests "${CMAKE_CURRENT_SOURCE_DIR}/faults/test_faults.cpp")
  target_link_libraries(rayonet_fault_tests PRIVATE rayonet_lib GTest::gtest GTest::gtest_main)
  target_include_directories(rayonet_fault_tests PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/..")
  target_compile_definitions(rayonet_fault_tests PRIVATE "RAYONET_TOOL=\"$<TARGET_FILE:rayonet>\"")
  add_dependencies(rayonet_fault_tests rayonet)
  rayonet_set_warnings(rayonet_fault_tests)
  gtest_discover_tests(rayonet_fault_tests
    TEST_PREFIX "faults."
    DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "${RAYONET_TEST_ENV}" TIMEOUT 600)
endif()

# The op tests of the kernels a device profile tunes (GEMM, batch norm, CBN, reductions), again
# with the gpu profile forced: the kernels a GPU runs, tested on whatever device is here. Not in
# the sanitizer build: it runs the same wrappers under the cpu profile (only the GEMM launches a
# different kernel), and these 2 minutes here would be several under the sanitizers.
if(NOT RAYONET_SANITIZE)
  add_test(NAME ops.gpu_profile
    COMMAND rayonet_tests "--gtest_filter=*Gemm*:*BatchNorm*:*Cbn*:*Reduce*")
  set_tests_properties(ops.gpu_profile PROPERTIES ENVIRONMENT "${RAYONET_TEST_ENV}" TIMEOUT 600)
  set_property(TEST ops.gpu_profile APPEND PROPERTY ENVIRONMENT "RAYONET_DEVICE_PROFILE=gpu")
endif()

# Label oclgrind (ctest -L oclgrind): each kernel family's tests at small shapes under Oclgrind,
# the OpenCL simulator, with each device profile forced; any diagnostic fails the test
# (tests/oclgrind/run_oclgrind.sh). Registered where oclgrind is installed (scripts/setup.sh),
# not in the sanitizer build (Oclgrind's runtime is preloaded into the process).
# --without-uninitialized, Oclgrind 21.10's limits: its uninitialised-value check aborts on
# LLVM's freeze instruction (gemm_pack_b, gemm_local, im2col_panels), and it does not see
# clEnqueueFillBuffer, so memory set by Context::fill (Tensor::zeros, batch norm's running
# statistics, Adam's m and v) reads as uninitialised; those families run with the other checks.
find_program(RAYONET_OCLGRIND oclgrind)
if(RAYONET_OCLGRIND AND NOT RAYONET_SANITIZE)
  function(rayonet_oclgrind_test family filter)  # ARGN: run_oclgrind.sh flags
    foreach(profile cpu gpu)
      set(name "oclgrind.${family}.${profile}")
      add_test(NAME ${name}
        COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/oclgrind/run_oclgrind.sh" ${ARGN} $<TARGET_FILE:rayonet_tests>
                "--gtest_filter=${filter}")
      set_tests_properties(${name} PROPERTIES LABELS oclgrind ENVIRONMENT "${RAYONET_TEST_ENV}" TIMEOUT 300)
      set_property(TEST ${name} APPEND PROPERTY ENVIRONMENT "RAYONET_DEVICE_PROFILE=${profile}")
    endforeach()
  endfunction()
  rayonet_oclgrind_test(gemm
    "AwkwardSizes/GemmTest.*/7x7x7_TA_TB_7:AwkwardSizes/GemmTest.*/33x7x1_TA_2:Views/GemmStridedTest.*/TT_packed:Gemm.OutputMaskMarksExactlyTheNonzeroBlocks:Gemm.NonzeroMaskOfAnyMatrixMatchesTheHost:Gemm.MaskedProductMatchesEigenAndReadsTheMask"
    --without-uninitialized)
  rayonet_oclgrind_test(conv2d
    "ResNetShapes/Conv2dTest.*/k3s1p1_n1c33_7x7_o7:ResNetShapes/Conv2dTest.*/k3s2p1_n1c7_7x13_o1:ResNetShapes/Conv2dTest.BackwardWeights*/k3s2p1_n3c7_13x13_o33_ws6174:ResNetShapes/Conv2dTest.BackwardWeights*/k1s2p0_n3c33_13x13_o7_bias_ws3234"
    --without-uninitialized)
  rayonet_oclgrind_test(conv2d_winograd
    "Winograd/Conv2dTest.Forward*/k3s1p1_n1c33_7x7_o7_winograd2:Winograd/Conv2dTest.Forward*/k3s1p2_n3c17_6x5_o19_bias_winograd2:Winograd/Conv2dTest.BackwardData*/k3s1p2_n3c17_6x5_o19_bias_winograd2:Winograd/Conv2dTest.BackwardWeights*/k3s1p1_n1c33_7x7_o7_winograd2:Winograd4/Conv2dTest.Forward*/k3s1p1_n1c33_7x7_o7_winograd4:Winograd4/Conv2dTest.Forward*/k3s1p2_n3c17_6x5_o19_bias_winograd4:Winograd4/Conv2dTest.BackwardData*/k3s1p2_n3c17_6x5_o19_bias_winograd4:Winograd4/Conv2dTest.BackwardWeights*/k3s1p1_n1c33_7x7_o7_winograd4"
    --without-uninitialized)
  rayonet_oclgrind_test(batchnorm
    "AwkwardSizes/BatchNormTest.*/1d_7x7_plain_train:AwkwardSizes/BatchNormTest.*/2d_3x7x5x5_affine_train:AwkwardSizes/BatchNormTest.*/1d_1x7_affine_eval:AwkwardSizes/BatchNormTest.*/2d_2x3x67x131_affine_train"
    --without-uninitialized)
  rayonet_oclgrind_test(cbn
    "AwkwardSizes/CbnTest.*/3x7x7_train_relu:AwkwardSizes/CbnTest.*/1x1x7_eval_relu:Cbn.ApplyIntoGemmPanels"
    --without-uninitialized)
  rayonet_oclgrind_test(adam "Adam.SeveralStepsMatchTorchFormulaInDouble:Adam.ZeroGrad" --without-uninitialized)
  # Rows and planes in processes of their own: after the rows_3x7 case, Oclgrind flags the
  # nchw_3x7x5x5 case's sums_merge for writing an uninitialised out_b although the results are
  # right and each case alone is clean (with the gpu profile at once; with the cpu profile, and
  # before the gpu profile's group reduction, when the pair runs twice: --gtest_repeat=2).
  rayonet_oclgrind_test(reduce_rows "AwkwardSizes/ReduceTest.*/rows_3x7")
  rayonet_oclgrind_test(reduce_planes "AwkwardSizes/ReduceTest.*/nchw_3x7x5x5")
  rayonet_oclgrind_test(pointwise
    "AwkwardSizes/PointwiseTest.MatchesDoubleReference/7:AwkwardSizes/PointwiseTest.MatchesDoubleReference/3x7x13")
  rayonet_oclgrind_test(sample "Sizes/SampleTest.*/1x7_7x13_33rays")
  rayonet_oclgrind_test(upsample "Upsample.AccumulatesThreeMapsOfDifferentSizes")
  rayonet_oclgrind_test(pool "GlobalAvgPool.ForwardAndBackwardMatchReference")
  # The stem pool's kernels take even and odd lanes by shuffles, whose unused half Oclgrind
  # counts as uninitialised; the generic kernels run by the k2s2p0 case.
  rayonet_oclgrind_test(maxpool
    "Shapes/MaxPool2dTest.*/k3s2p1_n3c7_13x13:Shapes/MaxPool2dTest.*/k3s2p1_n1c33_33x33:Shapes/MaxPool2dTest.*/k2s2p0_n2c3_8x9"
    --without-uninitialized)
  rayonet_oclgrind_test(loss "AwkwardSizes/LossTest.MatchesDoubleReference/5x37")
  rayonet_oclgrind_test(concat "Concat.ColumnsRoundTrip")
endif()
