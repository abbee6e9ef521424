#include <string>
#include <vector>

#include "core/ops/gemm_args.hpp"
#include "runtime/kernel_launch.hpp"
#include "tests/testing.hpp"

namespace rayonet {

// Debug builds build programs with -cl-kernel-arg-info for the launch checks; release builds
// keep today's options, so their programs and cache keys do not change.
TEST(KernelLaunch, ArgumentInfoOnlyInDebugBuilds) {
  const std::string& options = testing::device().programs().base_options();
#ifdef NDEBUG
  EXPECT_EQ(options.find("-cl-kernel-arg-info"), std::string::npos) << options;
#else
  EXPECT_NE(options.find("-cl-kernel-arg-info"), std::string::npos) << options;
#endif
}

// gemm.cl's gemm_reduce (M, N, splits, alpha, beta, P, ...) launched with one argument of
// the wrong type, or one too few, is refused before it runs; its argument struct's list runs.
TEST(KernelLaunch, DebugBuildsRefuseMistypedArguments) {
#ifdef NDEBUG
  GTEST_SKIP() << "release builds check no launch: their programs carry no argument information";
#else
  Context& ctx = testing::device();
  cl_kernel k = ctx.kernel("gemm.cl", "gemm_reduce");
  // The message of the Error that launching `list` throws ("" when it throws none).
  const auto launch_error = [&](const std::vector<KernelArg>& list) -> std::string {
    try {
      launch(ctx, k, {1, 1, 1}, {1, 1, 1}, list);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  GemmReduceArgs args;
  args.m = 1;
  args.n = 4;
  args.splits = 1;
  args.alpha = 2.0f;
  args.partials = ctx.upload(std::vector<float>{1, 2, 3, 4});
  args.split_stride = args.stride_p = 4;
  args.c = ctx.upload(std::vector<float>(4, 0.0f));
  args.ldc = args.stride_c = 4;
  EXPECT_EQ(launch_error(args.list()), "");
  EXPECT_EQ(ctx.download(args.c), (std::vector<float>{2, 4, 6, 8}));

  std::vector<KernelArg> alpha_as_int = args.list();
  alpha_as_int[3] = kernel_arg(2);
  EXPECT_EQ(launch_error(alpha_as_int),
            "kernel gemm_reduce: argument 3 (alpha) is declared float, the launch passes a value of type int");

  std::vector<KernelArg> uint_partials = args.list();
  uint_partials[5] = kernel_arg(ctx.alloc<std::uint32_t>(4));
  EXPECT_EQ(launch_error(uint_partials),
            "kernel gemm_reduce: argument 5 (P) is declared __global float*, the launch passes a buffer of uint*");

  std::vector<KernelArg> one_short = args.list();
  one_short.pop_back();
  EXPECT_EQ(launch_error(one_short), "kernel gemm_reduce takes 14 arguments, the launch passes 13");
  EXPECT_EQ(ctx.download(args.c), (std::vector<float>{2, 4, 6, 8})) << "a refused launch ran";
#endif
}

}  // namespace rayonet
