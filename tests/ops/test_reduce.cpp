#include <chrono>
#include <cstdio>
#include <cstring>
#include <map>
#include <ostream>

#include "core/ops/reduce.hpp"
#include "tests/fast_random.hpp"
#include "tests/reference/reduce.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace {

struct ReduceCase {
  bool nchw;
  std::int64_t n, c, h, w;  // rows layout: [n, c]; h, w unused
};

Tensor make_input(Context& ctx, const ReduceCase& p, const std::vector<float>& v) {
  return p.nchw ? Tensor::from_host(ctx, {p.n, p.c, p.h, p.w}, v) : Tensor::from_host(ctx, {p.n, p.c}, v);
}

std::size_t numel(const ReduceCase& p) { return static_cast<std::size_t>(p.n * p.c * (p.nchw ? p.h * p.w : 1)); }

std::string case_name(const ReduceCase& p) {
  return p.nchw ? "nchw_" + std::to_string(p.n) + "x" + std::to_string(p.c) + "x" + std::to_string(p.h) + "x" +
                      std::to_string(p.w)
                : "rows_" + std::to_string(p.n) + "x" + std::to_string(p.c);
}
void PrintTo(const ReduceCase& p, std::ostream* os) { *os << case_name(p); }

// A context on the test device with RAYONET_DEVICE_PROFILE=profile, made once and never
// destroyed (as testing::device(); the map too, or LeakSanitizer sees the contexts leak).
Context& context_with(const std::string& profile) {
  static auto* contexts = new std::map<std::string, Context*>;
  Context*& ctx = (*contexts)[profile];
  if (!ctx) {
    testing::ScopedVariable forced("RAYONET_DEVICE_PROFILE", profile);
    ctx = new Context(testing::device().device(), ContextOptions{});
  }
  return *ctx;
}

bool same_bits(const std::vector<float>& x, const std::vector<float>& y) {
  return x.size() == y.size() && std::memcmp(x.data(), y.data(), x.size() * sizeof(float)) == 0;
}

}  // namespace

class ReduceTest : public ::testing::TestWithParam<ReduceCase> {};

// Values of size ~1 summed in blocks of a few hundred, then merged: relative errors stay near
// 1e-6. The offsets check the shifted sums: with |mean| / std up to ~1700 the variance must not
// cancel against mean^2 (measured: ~1e-5 relative at offset 1000; a plain sum of squares in
// fp32 would lose every digit there).
TEST_P(ReduceTest, MomentsMatchDoubleReference) {
  const ReduceCase p = GetParam();
  Context& ctx = testing::device();
  for (const float offset : {0.0f, 100.0f, 1000.0f}) {
    auto v = testing::random_vector(numel(p), 11);
    for (float& x : v) x += offset;
    Tensor x = make_input(ctx, p, v);
    const ChannelLayout l = p.nchw ? nchw_layout(x) : rows_layout(x);
    Tensor mean = Tensor::empty(ctx, {p.c}), var = Tensor::empty(ctx, {p.c});
    channel_moments(ctx, x, l, mean, var);
    const auto want = reference::channel_moments(v, l.outer, l.channels, l.inner);
    EXPECT_TRUE(testing::all_close(mean.to_host(ctx), want.mean, 1e-6, 1e-6)) << "offset " << offset;
    EXPECT_TRUE(testing::all_close(var.to_host(ctx), want.var, 0, 1e-5 * (1 + offset / 200))) << "offset " << offset;
  }
}

TEST_P(ReduceTest, SumsMatchDoubleReference) {
  const ReduceCase p = GetParam();
  Context& ctx = testing::device();
  const auto av = testing::random_vector(numel(p), 12), bv = testing::random_vector(numel(p), 13);
  const auto shiftv = testing::random_vector(static_cast<std::size_t>(p.c), 14);
  Tensor a = make_input(ctx, p, av), b = make_input(ctx, p, bv), shift = Tensor::from_host(ctx, {p.c}, shiftv);
  const ChannelLayout l = p.nchw ? nchw_layout(a) : rows_layout(a);
  Tensor sa = Tensor::empty(ctx, {p.c}), sab = Tensor::empty(ctx, {p.c});
  channel_sums(ctx, a, b, shift, l, sa, sab);
  const auto want = reference::channel_sums(av, bv, shiftv, l.outer, l.channels, l.inner);
  const double tol = 1e-6 * static_cast<double>(l.count());
  EXPECT_TRUE(testing::all_close(sa.to_host(ctx), want.a, tol, 1e-5));
  EXPECT_TRUE(testing::all_close(sab.to_host(ctx), want.ab, tol, 1e-5));
}

INSTANTIATE_TEST_SUITE_P(
    AwkwardSizes, ReduceTest,
    ::testing::Values(ReduceCase{false, 1, 1, 0, 0}, ReduceCase{false, 3, 7, 0, 0}, ReduceCase{false, 33, 33, 0, 0},
                      ReduceCase{false, 257, 256, 0, 0}, ReduceCase{false, 1000, 3, 0, 0}, ReduceCase{true, 3, 7, 5, 5},
                      ReduceCase{true, 2, 3, 1, 1}, ReduceCase{true, 3, 1, 10, 13}, ReduceCase{true, 5, 4, 7, 9},
                      ReduceCase{true, 3, 33, 16, 16}, ReduceCase{true, 67, 2, 3, 3}),
    [](const ::testing::TestParamInfo<ReduceCase>& param_info) { return case_name(param_info.param); });

// The cpu profile builds reduce.cl with the options it always had (the program cache key that
// core/model/network_programs.cpp prebuilds); the gpu profile adds the group reduction.
TEST(ReduceProfiles, OptionsOfEachProfile) {
  EXPECT_EQ(reduce_options(cpu_profile(testing::device().device())), "-DLANES=64 -DVEC=8");
  const DeviceProfile gpu = gpu_profile(testing::device().device());
  EXPECT_EQ(reduce_options(gpu), "-DLANES=64 -DVEC=4 -DGROUP_REDUCE=1");
}

// The tree halves the group each step, so the group reduction needs a power-of-two LANES.
TEST(ReduceProfiles, CheckRejectsGroupsTheTreeCannotReduce) {
  const DeviceInfo& device = testing::device().device();
  DeviceProfile p = gpu_profile(device);
  p.check(device, "gpu");
  p.reduce_lanes = 48;
  EXPECT_THROW(p.check(device, "gpu"), Error);
  p.reduce_group = 0;  // one partial per work-item: any group size
  p.check(device, "gpu");
  p.reduce_group = 2;
  EXPECT_THROW(p.check(device, "gpu"), Error);
}

// Both profiles (the gpu one tree-reduces each group's lanes in __local memory) against the
// double-precision reference, twice each, bit for bit the same the second time: channels that
// are not a multiple of either VEC, planes that are not a multiple of LANES * VEC, single
// images, and enough images for several groups per channel.
TEST(ReduceProfiles, BothProfilesMatchDoubleReferenceAndRepeatBitwise) {
  ASSERT_EQ(context_with("gpu").profile().reduce_group, 1);
  ASSERT_EQ(context_with("cpu").profile().reduce_group, 0);
  const ReduceCase cases[] = {{true, 1, 5, 7, 9},   {true, 1, 3, 17, 19}, {true, 3, 9, 1, 1},
                              {true, 150, 3, 33, 33}, {false, 1, 7, 0, 0},  {false, 70, 13, 0, 0}};
  for (const char* profile : {"cpu", "gpu"}) {
    Context& ctx = context_with(profile);
    for (const ReduceCase& p : cases) {
      SCOPED_TRACE(std::string(profile) + " " + case_name(p));
      auto v = testing::random_vector(numel(p), 21);
      for (float& x : v) x += 100.0f;
      const auto bv = testing::random_vector(numel(p), 22);
      const auto shiftv = testing::random_vector(static_cast<std::size_t>(p.c), 23);
      Tensor x = make_input(ctx, p, v), b = make_input(ctx, p, bv), shift = Tensor::from_host(ctx, {p.c}, shiftv);
      const ChannelLayout l = p.nchw ? nchw_layout(x) : rows_layout(x);
      std::vector<float> first[4];
      for (int run = 0; run < 2; ++run) {
        Tensor mean = Tensor::empty(ctx, {p.c}), var = Tensor::empty(ctx, {p.c});
        Tensor sa = Tensor::empty(ctx, {p.c}), sab = Tensor::empty(ctx, {p.c});
        channel_moments(ctx, x, l, mean, var);
        channel_sums(ctx, x, b, shift, l, sa, sab);
        const std::vector<float> got[4] = {mean.to_host(ctx), var.to_host(ctx), sa.to_host(ctx), sab.to_host(ctx)};
        for (int k = 0; k < 4; ++k) {
          if (run == 0)
            first[k] = got[k];
          else
            EXPECT_TRUE(same_bits(got[k], first[k])) << "output " << k << " differs in the second run";
        }
      }
      const auto moments = reference::channel_moments(v, l.outer, l.channels, l.inner);
      const auto sums = reference::channel_sums(v, bv, shiftv, l.outer, l.channels, l.inner);
      const double tol = 1e-6 * static_cast<double>(l.count());
      EXPECT_TRUE(testing::all_close(first[0], moments.mean, 1e-6, 1e-6));
      EXPECT_TRUE(testing::all_close(first[1], moments.var, 0, 1.5e-5));
      // a is about 100 (the offset), so the sums are 100 times those of SumsMatchDoubleReference.
      EXPECT_TRUE(testing::all_close(first[2], sums.a, tol * 100, 1e-5));
      EXPECT_TRUE(testing::all_close(first[3], sums.ab, tol * 100, 1e-5));
    }
  }
}

TEST(Reduce, SumAndSumOfSquaresWithZeroShift) {
  Context& ctx = testing::device();
  const std::int64_t R = 300, C = 5;
  const auto v = testing::random_vector(static_cast<std::size_t>(R * C), 15);
  Tensor x = Tensor::from_host(ctx, {R, C}, v), zero = Tensor::zeros(ctx, {C});
  Tensor sum = Tensor::empty(ctx, {C}), sumsq = Tensor::empty(ctx, {C});
  channel_sums(ctx, x, x, zero, rows_layout(x), sum, sumsq);
  std::vector<double> want_sum(C), want_sq(C);
  for (std::int64_t i = 0; i < R * C; ++i) {
    const double xi = v[static_cast<std::size_t>(i)];
    want_sum[static_cast<std::size_t>(i % C)] += xi;
    want_sq[static_cast<std::size_t>(i % C)] += xi * xi;
  }
  EXPECT_TRUE(testing::all_close(sum.to_host(ctx), want_sum, 1e-4, 1e-5));
  EXPECT_TRUE(testing::all_close(sumsq.to_host(ctx), want_sq, 1e-4, 1e-5));
}

// Views that start inside their buffer (the kernels take an offset) give the same result as a copy.
TEST(Reduce, HonoursTensorOffsets) {
  Context& ctx = testing::device();
  const auto v = testing::random_vector(40 * 6, 16);
  Tensor whole = Tensor::from_host(ctx, {40, 6}, v);
  Tensor view = whole.slice_rows(13, 20);
  Tensor mean = Tensor::empty(ctx, {6}), var = Tensor::empty(ctx, {6});
  channel_moments(ctx, view, rows_layout(view), mean, var);
  const std::vector<float> sub(v.begin() + 13 * 6, v.begin() + 33 * 6);
  const auto want = reference::channel_moments(sub, 20, 6, 1);
  EXPECT_TRUE(testing::all_close(mean.to_host(ctx), want.mean, 1e-6, 1e-5));
  EXPECT_TRUE(testing::all_close(var.to_host(ctx), want.var, 1e-6, 1e-5));
}

// The model's largest reductions: BatchNorm1d over 65536 rays x 256 channels, and an NCHW map.
TEST(Reduce, LargeReductionsAreBitwiseDeterministic) {
  Context& ctx = testing::device();
  const auto rows = testing::fast_random_vector(65536 * 256, 17, -2.0f, 3.0f);
  const auto planes = testing::fast_random_vector(8 * 16 * 56 * 56, 18, -2.0f, 3.0f);
  Tensor xr = Tensor::from_host(ctx, {65536, 256}, rows), xp = Tensor::from_host(ctx, {8, 16, 56, 56}, planes);
  for (const auto& [x, l] : {std::pair{xr, rows_layout(xr)}, std::pair{xp, nchw_layout(xp)}}) {
    Tensor zero = Tensor::zeros(ctx, {l.channels});
    std::vector<float> first[4];
    for (int run = 0; run < 3; ++run) {
      Tensor mean = Tensor::empty(ctx, {l.channels}), var = Tensor::empty(ctx, {l.channels});
      Tensor sum = Tensor::empty(ctx, {l.channels}), sumsq = Tensor::empty(ctx, {l.channels});
      channel_moments(ctx, x, l, mean, var);
      channel_sums(ctx, x, x, zero, l, sum, sumsq);
      const std::vector<float> got[4] = {mean.to_host(ctx), var.to_host(ctx), sum.to_host(ctx), sumsq.to_host(ctx)};
      for (int k = 0; k < 4; ++k) {
        if (run == 0)
          first[k] = got[k];
        else
          EXPECT_EQ(got[k], first[k]) << "output " << k << " differs in run " << run;
      }
    }
    // And close to the truth: uniform on [-2, 3) has mean 0.5 and variance 25/12.
    const auto mean = reference::channel_moments(x.to_host(ctx), l.outer, l.channels, l.inner);
    EXPECT_TRUE(testing::all_close(first[0], mean.mean, 1e-5, 1e-5));
    EXPECT_TRUE(testing::all_close(first[1], mean.var, 1e-5, 1e-5));
  }
}

TEST(Reduce, RejectsBadShapesBeforeEnqueueing) {
  Context& ctx = testing::device();
  Tensor x = Tensor::zeros(ctx, {6, 4}), c4 = Tensor::zeros(ctx, {4}), c3 = Tensor::zeros(ctx, {3});
  Tensor m4 = Tensor::zeros(ctx, {1, 4});
  EXPECT_THROW(channel_moments(ctx, x, rows_layout(x), c3, c4), Error);          // mean has the wrong size
  EXPECT_THROW(channel_moments(ctx, x, rows_layout(x), m4, c4), Error);          // mean is not a vector
  EXPECT_THROW(channel_moments(ctx, x, ChannelLayout{6, 4, 2}, c4, c4), Error);  // layout larger than x
  EXPECT_THROW(channel_moments(ctx, x, ChannelLayout{0, 4, 1}, c4, c4), Error);  // empty layout
  Tensor e = Tensor::zeros(ctx, {0, 4});
  EXPECT_THROW(channel_moments(ctx, e, rows_layout(e), c4, c4), Error);
  EXPECT_THROW(rows_layout(Tensor::zeros(ctx, {2, 3, 4})), Error);
  EXPECT_THROW(nchw_layout(x), Error);
  Tensor y = Tensor::zeros(ctx, {6, 3});
  EXPECT_THROW(channel_sums(ctx, x, y, c4, rows_layout(x), c4, c4), Error);  // b does not match
  EXPECT_THROW(channel_sums(ctx, x, x, c3, rows_layout(x), c4, c4), Error);  // shift has the wrong size
  EXPECT_THROW(merge_sums(ctx, x.buffer(), 4, 4, c4, c4), Error);            // 24 floats < 2 x 4 x 4
  EXPECT_THROW(merge_sums(ctx, x.buffer(), 3, 4, c3, c4), Error);            // output of the wrong size
}

// Throughput of one pass over the model's shapes; run with --gtest_also_run_disabled_tests.
TEST(Reduce, DISABLED_Throughput) {
  Context& ctx = testing::device();
  Tensor xr = Tensor::from_host(ctx, {65536, 256}, testing::fast_random_vector(65536 * 256, 19));
  Tensor xp = Tensor::from_host(ctx, {64, 64, 112, 112}, testing::fast_random_vector(64 * 64 * 112 * 112, 20));
  for (const auto& [name, x, l] :
       {std::tuple{"rows 65536x256", xr, rows_layout(xr)}, std::tuple{"nchw 64x64x112x112", xp, nchw_layout(xp)}}) {
    Tensor mean = Tensor::empty(ctx, {l.channels}), var = Tensor::empty(ctx, {l.channels});
    channel_moments(ctx, x, l, mean, var);
    ctx.finish();
    const int reps = 5;
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < reps; ++i) channel_moments(ctx, x, l, mean, var);
    ctx.finish();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / reps;
    std::printf("channel_moments %s: %.2f ms, %.2f GB/s\n", name, s * 1e3, x.numel() * 4.0 / s / 1e9);
  }
}

}  // namespace rayonet
