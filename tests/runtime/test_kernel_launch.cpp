#include <string>
#include <vector>

#include "core/ops/gemm_args.hpp"
#include "core/ops/kernel_args.hpp"
#include "runtime/kernel_launch.hpp"
#include "tests/testing.hpp"

namespace rayonet {

#ifndef NDEBUG
namespace {

// The message of the Error that launching `list` over one group of `global` work-items
// throws ("" when it throws none). Only debug builds check launches.
std::string launch_error(Context& ctx, cl_kernel k, std::size_t global, const std::vector<KernelArg>& list) {
  try {
    launch(ctx, k, {global}, {global}, list);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace
#endif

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
  const auto reduce_error = [&](const std::vector<KernelArg>& list) { return launch_error(ctx, k, 1, list); };
  GemmReduceArgs args;
  args.m = 1;
  args.n = 4;
  args.splits = 1;
  args.alpha = 2.0f;
  args.partials = ctx.upload(std::vector<float>{1, 2, 3, 4});
  args.split_stride = args.stride_p = 4;
  args.c.buffer = ctx.upload(std::vector<float>(4, 0.0f));
  args.ldc = args.stride_c = 4;
  EXPECT_EQ(reduce_error(args.list()), "");
  EXPECT_EQ(ctx.download(args.c.buffer), (std::vector<float>{2, 4, 6, 8}));

  std::vector<KernelArg> alpha_as_int = args.list();
  alpha_as_int[3] = kernel_arg(2);
  EXPECT_EQ(reduce_error(alpha_as_int),
            "kernel gemm_reduce: argument 3 (alpha) is declared float, the launch passes a value of type int");

  std::vector<KernelArg> uint_partials = args.list();
  uint_partials[5] = kernel_arg(ctx.alloc<std::uint32_t>(4));
  EXPECT_EQ(reduce_error(uint_partials),
            "kernel gemm_reduce: argument 5 (P) is declared __global float*, the launch passes a buffer of uint*");

  std::vector<KernelArg> one_short = args.list();
  one_short.pop_back();
  EXPECT_EQ(reduce_error(one_short), "kernel gemm_reduce takes 15 arguments, the launch passes 14");
  EXPECT_EQ(ctx.download(args.c.buffer), (std::vector<float>{2, 4, 6, 8})) << "a refused launch ran";
#endif
}

// pointwise.cl's add (n, a, a_off, b, b_off, out, out_off), its list built with KernelArgs:
// an argument of the wrong type, or one the kernel names otherwise, is refused before it runs.
TEST(KernelLaunch, DebugBuildsRefuseMisnamedArguments) {
#ifdef NDEBUG
  GTEST_SKIP() << "release builds check no launch: their programs carry no argument information";
#else
  Context& ctx = testing::device();
  cl_kernel k = ctx.kernel("pointwise.cl", "add");
  const Tensor a = Tensor::from_host(ctx, {4}, {1, 2, 3, 4}), b = Tensor::from_host(ctx, {4}, {10, 20, 30, 40});
  const Tensor out = Tensor::zeros(ctx, {4});
  EXPECT_EQ(launch_error(ctx, k, 4, KernelArgs().arg("n", 4).arg("a", a).arg("b", b).arg("out", out).list()), "");
  EXPECT_EQ(out.to_host(ctx), (std::vector<float>{11, 22, 33, 44}));

  const Tensor zeros = Tensor::zeros(ctx, {4});
  EXPECT_EQ(launch_error(ctx, k, 4, KernelArgs().arg("n", 4.0f).arg("a", a).arg("b", b).arg("out", zeros).list()),
            "kernel add: argument 0 (n) is declared int, the launch passes a value of type float");
  EXPECT_EQ(launch_error(ctx, k, 4,
                         KernelArgs().arg("n", 4).arg("a", operand(ctx.alloc<int>(4))).arg("b", b).arg("out", zeros)
                             .list()),
            "kernel add: argument 1 (a) is declared __global float*, the launch passes a buffer of int*");
  EXPECT_EQ(launch_error(ctx, k, 4, KernelArgs().arg("n", 4).arg("b", b).arg("a", a).arg("out", zeros).list()),
            "kernel add: argument 1 is a, the launch passes b there");
  EXPECT_EQ(zeros.to_host(ctx), std::vector<float>(4, 0.0f)) << "a refused launch ran";
#endif
}

}  // namespace rayonet
