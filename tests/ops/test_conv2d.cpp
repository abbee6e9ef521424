#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "core/ops/conv2d.hpp"
#include "core/ops/conv2d_winograd.hpp"
#include "core/ops/gemm.hpp"
#include "tests/fast_random.hpp"
#include "tests/reference/conv2d.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace {

using reference::Conv2dDims;

struct ConvCase {
  Conv2dDims d;
  bool bias;
  std::int64_t workspace = Conv2dParams{}.max_workspace_floats;  // smaller: several im2col chunks
  // 2 or 4: run with the Winograd path of that tile on from one input channel (3x3 stride-1
  // forwards and data gradients take it); 0: with the device's own profile.
  int winograd = 0;
};

Shape x_shape(const Conv2dDims& d) { return {d.n, d.cin, d.h, d.w}; }
Shape w_shape(const Conv2dDims& d) { return {d.cout, d.cin, d.kh, d.kw}; }
Shape y_shape(const Conv2dDims& d) { return {d.n, d.cout, d.oh(), d.ow()}; }

constexpr std::int64_t kDefaultWorkspace = Conv2dParams{}.max_workspace_floats;

Conv2dParams params_of(const ConvCase& c) {
  Conv2dParams p;
  p.stride = c.d.stride;
  p.padding = c.d.pad;
  p.max_workspace_floats = c.workspace;
  return p;
}

// Values in [-1, 1) sum `terms` products in fp32. Recursive summation errs by at most
// terms * u * sum|product| (u = 6e-8), but the rounding errors are random in practice and
// grow like sqrt(terms); the bound 1e-4 * (1 + terms / 64) (as for gemm) holds any summation
// order with a wide margin while still catching a missing or doubled term.
double atol_for(int terms) { return 1e-4 * (1 + terms / 64.0); }
constexpr double kRtol = 1e-4;

// Random inputs and upstream gradient for one case, on the host and on the device.
struct ConvData {
  std::vector<float> x, w, b, dy;
  Tensor tx, tw, tb, tdy;
  ConvData(Context& ctx, const Conv2dDims& d)
      : x(testing::random_vector(d.x_size(), 11)),
        w(testing::random_vector(d.w_size(), 12)),
        b(testing::random_vector(static_cast<std::size_t>(d.cout), 13)),
        dy(testing::random_vector(d.y_size(), 14)),
        tx(Tensor::from_host(ctx, x_shape(d), x)),
        tw(Tensor::from_host(ctx, w_shape(d), w)),
        tb(Tensor::from_host(ctx, {d.cout}, b)),
        tdy(Tensor::from_host(ctx, y_shape(d), dy)) {}
};

// The profile with the F(2x2, 3x3) Winograd path on from `min_channels` input channels (0:
// off), every pass, whatever the number of tiles, and F(4x4, 3x3) off.
DeviceProfile with_winograd_from(const DeviceProfile& profile, int min_channels) {
  DeviceProfile p = profile;
  p.conv_winograd_min_channels = p.conv_winograd_weight_grad_min_channels = min_channels;
  p.conv_winograd_min_tiles = 0;
  p.conv_winograd4_min_channels = 0;
  return p;
}

// The same with the forward (and stride-1 data gradient) by F(4x4, 3x3) from `min_channels` on.
DeviceProfile with_winograd4_from(const DeviceProfile& profile, int min_channels) {
  DeviceProfile p = with_winograd_from(profile, min_channels);
  p.conv_winograd4_min_channels = min_channels;
  p.conv_winograd4_min_tiles = p.conv_winograd4_min_tiles_per_call = 0;
  return p;
}

class Conv2dTest : public ::testing::TestWithParam<ConvCase> {
 protected:
  void SetUp() override {
    // The Winograd cases also store every transform's output past the caches (the small
    // shapes' arrays are far below the device's own threshold).
    DeviceProfile p = GetParam().winograd == 4 ? with_winograd4_from(saved_, 1) : with_winograd_from(saved_, 1);
    p.streaming_store_min_kib = 1;
    if (GetParam().winograd) testing::device().set_profile(p);
  }
  void TearDown() override { testing::device().set_profile(saved_); }

 private:
  const DeviceProfile saved_ = testing::device().profile();
};

TEST_P(Conv2dTest, ForwardMatchesReference) {
  const ConvCase c = GetParam();
  Context& ctx = testing::device();
  const ConvData data(ctx, c.d);
  const Tensor y = conv2d_forward(ctx, data.tx, data.tw, c.bias ? &data.tb : nullptr, params_of(c));
  ASSERT_EQ(y.shape(), y_shape(c.d));
  const auto want = reference::conv2d_forward(c.d, data.x, data.w, c.bias ? &data.b : nullptr);
  EXPECT_TRUE(testing::all_close(y.to_host(ctx), want, atol_for(c.d.cin * c.d.kh * c.d.kw), kRtol));
}

// The fused epilogue: relu(conv + bias + residual), with the residual another tensor and with
// the residual y itself (y holding it before the call). dy stands in for the residual map.
TEST_P(Conv2dTest, ForwardEpilogueAddsTheResidualThenTheReLU) {
  const ConvCase c = GetParam();
  Context& ctx = testing::device();
  const ConvData data(ctx, c.d);
  std::vector<double> want = reference::conv2d_forward(c.d, data.x, data.w, c.bias ? &data.b : nullptr);
  for (std::size_t i = 0; i < want.size(); ++i) want[i] = std::max(0.0, want[i] + data.dy[i]);
  const Tensor* bias = c.bias ? &data.tb : nullptr;
  const Tensor y = conv2d_forward(ctx, data.tx, data.tw, bias, params_of(c), {&data.tdy, true});
  Tensor in_place = Tensor::from_host(ctx, y_shape(c.d), data.dy);
  conv2d_forward(ctx, data.tx, data.tw, bias, params_of(c), in_place, {&in_place, true});
  const double atol = atol_for(c.d.cin * c.d.kh * c.d.kw);
  EXPECT_TRUE(testing::all_close(y.to_host(ctx), want, atol, kRtol));
  EXPECT_TRUE(testing::all_close(in_place.to_host(ctx), want, atol, kRtol));
}

TEST_P(Conv2dTest, BackwardDataMatchesReference) {
  const ConvCase c = GetParam();
  Context& ctx = testing::device();
  const ConvData data(ctx, c.d);
  const Tensor dx = conv2d_backward_data(ctx, data.tdy, data.tw, x_shape(c.d), params_of(c));
  ASSERT_EQ(dx.shape(), x_shape(c.d));
  const auto want = reference::conv2d_backward_data(c.d, data.dy, data.w);
  EXPECT_TRUE(testing::all_close(dx.to_host(ctx), want, atol_for(c.d.cout * c.d.kh * c.d.kw), kRtol));
}

TEST_P(Conv2dTest, BackwardWeightsMatchesReference) {
  const ConvCase c = GetParam();
  Context& ctx = testing::device();
  const ConvData data(ctx, c.d);
  const Conv2dWeightGrads g = conv2d_backward_weights(ctx, data.tx, data.tdy, w_shape(c.d), c.bias, params_of(c));
  ASSERT_EQ(g.weight.shape(), w_shape(c.d));
  const int terms = c.d.n * c.d.oh() * c.d.ow();
  EXPECT_TRUE(testing::all_close(g.weight.to_host(ctx), reference::conv2d_backward_weights(c.d, data.x, data.dy),
                                 atol_for(terms), kRtol));
  if (c.bias)
    EXPECT_TRUE(
        testing::all_close(g.bias.to_host(ctx), reference::conv2d_backward_bias(c.d, data.dy), atol_for(terms), kRtol));
  else
    EXPECT_TRUE(g.bias.empty());
}

TEST_P(Conv2dTest, RunsAreBitwiseIdentical) {
  const ConvCase c = GetParam();
  Context& ctx = testing::device();
  const ConvData data(ctx, c.d);
  const auto run = [&] {
    std::vector<std::vector<float>> out;
    out.push_back(conv2d_forward(ctx, data.tx, data.tw, c.bias ? &data.tb : nullptr, params_of(c)).to_host(ctx));
    out.push_back(conv2d_backward_data(ctx, data.tdy, data.tw, x_shape(c.d), params_of(c)).to_host(ctx));
    const Conv2dWeightGrads g = conv2d_backward_weights(ctx, data.tx, data.tdy, w_shape(c.d), c.bias, params_of(c));
    out.push_back(g.weight.to_host(ctx));
    if (c.bias) out.push_back(g.bias.to_host(ctx));
    return out;
  };
  EXPECT_EQ(run(), run());
}

// The same values as a view that starts 5 floats into a larger buffer (as a parameter inside
// ModelWeights' flat buffer, or one image of a batch).
Tensor offset_view(Context& ctx, const Shape& shape, const std::vector<float>& values) {
  std::vector<float> padded(5, 0.0f);
  padded.insert(padded.end(), values.begin(), values.end());
  padded.push_back(0.0f);
  const Tensor whole = Tensor::from_host(ctx, {static_cast<std::int64_t>(padded.size())}, padded);
  return Tensor(shape, whole.buffer().slice(5, values.size()));
}

TEST_P(Conv2dTest, ViewsAtAnOffsetGiveTheSameResults) {
  const ConvCase c = GetParam();
  Context& ctx = testing::device();
  const ConvData data(ctx, c.d);
  const Tensor x = offset_view(ctx, x_shape(c.d), data.x), w = offset_view(ctx, w_shape(c.d), data.w),
               b = offset_view(ctx, {c.d.cout}, data.b), dy = offset_view(ctx, y_shape(c.d), data.dy);
  const Conv2dParams p = params_of(c);
  EXPECT_EQ(conv2d_forward(ctx, x, w, c.bias ? &b : nullptr, p).to_host(ctx),
            conv2d_forward(ctx, data.tx, data.tw, c.bias ? &data.tb : nullptr, p).to_host(ctx));
  EXPECT_EQ(conv2d_backward_data(ctx, dy, w, x_shape(c.d), p).to_host(ctx),
            conv2d_backward_data(ctx, data.tdy, data.tw, x_shape(c.d), p).to_host(ctx));
  const Conv2dWeightGrads got = conv2d_backward_weights(ctx, x, dy, w_shape(c.d), c.bias, p);
  const Conv2dWeightGrads want = conv2d_backward_weights(ctx, data.tx, data.tdy, w_shape(c.d), c.bias, p);
  EXPECT_EQ(got.weight.to_host(ctx), want.weight.to_host(ctx));
  if (c.bias) {
    EXPECT_EQ(got.bias.to_host(ctx), want.bias.to_host(ctx));
  }
  // Written into views 5 floats into buffers that hold NaN (a parameter's gradient inside the
  // flat buffer), the floats around them left as they were.
  const auto nan_buffer = [&](std::int64_t n) {
    return Tensor::from_host(ctx, {n + 6}, std::vector<float>(static_cast<std::size_t>(n + 6), std::nanf("")));
  };
  const std::int64_t w_count = want.weight.numel();
  const Tensor w_whole = nan_buffer(w_count), b_whole = nan_buffer(c.d.cout);
  Tensor into_w(w_shape(c.d), w_whole.buffer().slice(5, static_cast<std::size_t>(w_count)));
  Tensor into_b({c.d.cout}, b_whole.buffer().slice(5, static_cast<std::size_t>(c.d.cout)));
  conv2d_backward_weights(ctx, x, dy, p, into_w, c.bias ? &into_b : nullptr);
  EXPECT_EQ(into_w.to_host(ctx), want.weight.to_host(ctx));
  if (c.bias) {
    EXPECT_EQ(into_b.to_host(ctx), want.bias.to_host(ctx));
  }
  for (const Tensor* whole : {&w_whole, &b_whole}) {
    const std::vector<float> all = whole->to_host(ctx);
    for (std::size_t i : {std::size_t{0}, std::size_t{4}, all.size() - 1}) EXPECT_TRUE(std::isnan(all[i])) << i;
  }
}

std::string case_name(const ::testing::TestParamInfo<ConvCase>& param_info) {
  const ConvCase& c = param_info.param;
  const Conv2dDims& d = c.d;
  return "k" + std::to_string(d.kh) + "s" + std::to_string(d.stride) + "p" + std::to_string(d.pad) + "_n" +
         std::to_string(d.n) + "c" + std::to_string(d.cin) + "_" + std::to_string(d.h) + "x" + std::to_string(d.w) +
         "_o" + std::to_string(d.cout) + (c.bias ? "_bias" : "") +
         (c.workspace < Conv2dParams{}.max_workspace_floats ? "_ws" + std::to_string(c.workspace) : "") +
         (c.winograd ? "_winograd" + std::to_string(c.winograd) : "");
}

// Every kernel/stride/padding of ResNet-18 (7x7/2 p3, 3x3/1 p1, 3x3/2 p1, 1x1/2, 1x1/1), with
// batch 1 and 3, channel counts and spatial sizes that are no tile multiple, non-square inputs,
// with and without bias, and with workspaces for one image per chunk and for chunks of 2 + 1
// (the weight gradient writes its columns per chunk). The weight gradient sums each image in
// blocks of 256 output pixels, none spanning two images: at 25x23 an image has 575 (blocks of
// 256, 256 and 63, the next image's first block right after a partial one); a 7x7/2 conv on
// 37x41, one image per chunk, 399 (256 + 143); at 16x32, 512 (two whole blocks per image, the
// next image's first right after a whole one), with K = 32 * 9 whole GEMM panels, so the
// columns have no zero lanes. Two at the network's own sizes: conv1 (7x7/2 at 224 px, rows
// longer than col2im's private run of 64 pixels) and layer1 (3x3/1 at 56 px, 64 channels).
INSTANTIATE_TEST_SUITE_P(
    ResNetShapes, Conv2dTest,
    ::testing::Values(ConvCase{{1, 3, 33, 33, 7, 7, 7, 2, 3}, false}, ConvCase{{3, 3, 13, 13, 5, 7, 7, 2, 3}, true, 1},
                      ConvCase{{3, 7, 13, 13, 33, 3, 3, 1, 1}, true}, ConvCase{{1, 33, 7, 7, 7, 3, 3, 1, 1}, false},
                      ConvCase{{3, 1, 13, 7, 3, 3, 3, 1, 1}, false, 1},
                      ConvCase{{3, 7, 13, 13, 33, 3, 3, 2, 1}, false, 2 * 63 * 49},
                      ConvCase{{1, 1, 33, 33, 3, 3, 3, 2, 1}, true}, ConvCase{{1, 7, 7, 13, 1, 3, 3, 2, 1}, false},
                      ConvCase{{3, 33, 13, 13, 7, 1, 1, 2, 0}, false}, ConvCase{{1, 7, 7, 7, 33, 1, 1, 2, 0}, true},
                      ConvCase{{3, 33, 13, 13, 7, 1, 1, 2, 0}, true, 2 * 33 * 49},
                      ConvCase{{3, 33, 13, 13, 7, 1, 1, 1, 0}, true}, ConvCase{{1, 7, 33, 33, 3, 1, 1, 1, 0}, false},
                      ConvCase{{3, 33, 13, 13, 7, 1, 1, 1, 0}, false, 2 * 33 * 169},
                      ConvCase{{3, 7, 25, 23, 33, 3, 3, 1, 1}, false, 2 * 63 * 575},
                      ConvCase{{2, 3, 37, 41, 4, 7, 7, 2, 3}, true, 147 * 399},
                      ConvCase{{2, 32, 16, 32, 5, 3, 3, 1, 1}, false},
                      // Weight gradients over the pixels of several images (324 per image, the
                      // last block under half full; K = 45, two panels): blocks that straddle
                      // images, batched with a partial last block (8 images: 11 blocks), and
                      // chunks of 3, 3 and 2; 19 images of 100 pixels, 8 blocks, the fewest
                      // that are batched.
                      ConvCase{{8, 5, 35, 35, 5, 3, 3, 2, 1}, true}, ConvCase{{8, 5, 35, 35, 5, 3, 3, 2, 1}, false, 3 * 45 * 324},
                      ConvCase{{19, 5, 19, 19, 3, 3, 3, 2, 1}, false},
                      ConvCase{{1, 3, 224, 224, 2, 7, 7, 2, 3}, false}, ConvCase{{1, 64, 56, 56, 3, 3, 3, 1, 1}, false}),
    case_name);

// A stride-1 data gradient runs as a forward convolution of dy at padding K - 1 - pad when
// that is not negative: at pad 0 (dy padded by 2), with a 5x5 kernel, and, past it, at pad 3
// of a 3x3 kernel, which takes the column path.
INSTANTIATE_TEST_SUITE_P(StrideOnePaddings, Conv2dTest,
                         ::testing::Values(ConvCase{{2, 5, 9, 11, 6, 3, 3, 1, 0}, true},
                                           ConvCase{{2, 4, 8, 10, 3, 5, 5, 1, 2}, false, 1},
                                           ConvCase{{1, 3, 6, 6, 4, 3, 3, 1, 3}, false}),
                         case_name);

// The Winograd paths (3x3, stride 1), with tiles of 2x2 and of 4x4 pixels: output sizes that
// are and are not tile multiples (tiles past the output's edge), paddings 0, 1 and 2 (the data
// gradient's 2, 1 and 0), channel counts past a multiple of the 16 lanes, a chunk of 16 tiles or
// fewer (GEMM panels 16 wide) and of several images, chunks of 2 + 1 images (of one image each
// in F(4x4)'s data gradient and in the weight gradient), and layer4 at batch 1 and layer3 at
// batch 2 at the network's sizes.
std::vector<ConvCase> winograd_cases(int tile) {
  const std::int64_t elements = (tile + 2) * (tile + 2), tiles_per_image = (13 + tile - 1) / tile * ((13 + tile - 1) / tile);
  return {ConvCase{{3, 7, 13, 13, 33, 3, 3, 1, 1}, true, kDefaultWorkspace, tile},
          ConvCase{{2, 5, 9, 11, 6, 3, 3, 1, 0}, false, kDefaultWorkspace, tile},
          ConvCase{{3, 17, 6, 5, 19, 3, 3, 1, 2}, true, kDefaultWorkspace, tile},
          ConvCase{{1, 33, 7, 7, 7, 3, 3, 1, 1}, false, kDefaultWorkspace, tile},
          ConvCase{{3, 7, 13, 13, 33, 3, 3, 1, 1}, false, elements * 7 * tiles_per_image * 2, tile},
          ConvCase{{1, 512, 7, 7, 512, 3, 3, 1, 1}, true, kDefaultWorkspace, tile},
          ConvCase{{2, 256, 14, 14, 256, 3, 3, 1, 1}, false, kDefaultWorkspace, tile}};
}
INSTANTIATE_TEST_SUITE_P(Winograd, Conv2dTest, ::testing::ValuesIn(winograd_cases(2)), case_name);
INSTANTIATE_TEST_SUITE_P(Winograd4, Conv2dTest, ::testing::ValuesIn(winograd_cases(4)), case_name);

// The Winograd paths run where the profile asks for them, and differ from the column path's
// result by rounding only: layer3's shape at batch 1, the forward with bias, ReLU and a
// residual, and the weight gradient, each with tiles of 2x2 and of 4x4.
TEST(Conv2dWinograd, IsTakenWhereTheProfileSaysAndAgreesWithTheColumnPath) {
  Context& ctx = testing::device();
  const DeviceProfile saved = ctx.profile();
  const Conv2dDims d{1, 256, 14, 14, 256, 3, 3, 1, 1};
  const ConvData data(ctx, d);
  Conv2dParams p;
  p.padding = 1;
  for (const WinogradPass pass : {WinogradPass::Forward, WinogradPass::WeightGradient}) {
    EXPECT_TRUE(winograd_applies(with_winograd_from(saved, 256), pass, 256, 3, p));
    EXPECT_FALSE(winograd_applies(with_winograd_from(saved, 257), pass, 256, 3, p));
    EXPECT_FALSE(winograd_applies(with_winograd_from(saved, 0), pass, 256, 3, p));
    Conv2dParams strided = p;
    strided.stride = 2;
    EXPECT_FALSE(winograd_applies(with_winograd_from(saved, 1), pass, 256, 3, strided));
    EXPECT_FALSE(winograd_applies(with_winograd_from(saved, 1), pass, 256, 5, p));
  }
  // 49 tiles of 2x2 pixels cover the 14x14 output, 16 tiles of 4x4.
  const auto tile = [&](const DeviceProfile& profile, WinogradCall kernels, const Conv2dParams& params) {
    return winograd_tile(profile, 256, 3, data.tx.shape(), params, kernels);
  };
  constexpr WinogradCall once = WinogradCall::ForwardTransformedOnce, per_call = WinogradCall::ForwardTransformedPerCall;
  DeviceProfile tiles_49 = with_winograd_from(saved, 1), tiles_50 = tiles_49;
  tiles_49.conv_winograd_min_tiles = 49;
  tiles_50.conv_winograd_min_tiles = 50;
  EXPECT_EQ(tile(tiles_49, per_call, p), 2);
  EXPECT_EQ(tile(tiles_50, per_call, p), 0);
  EXPECT_EQ(tile(tiles_50, once, p), 2);
  DeviceProfile tiles4_16 = with_winograd4_from(saved, 256);
  tiles4_16.conv_winograd4_min_tiles = 16;
  tiles4_16.conv_winograd4_min_tiles_per_call = 17;
  EXPECT_EQ(tile(tiles4_16, once, p), 4);
  EXPECT_EQ(tile(tiles4_16, per_call, p), 2);
  DeviceProfile tiles4_17 = tiles4_16;
  tiles4_17.conv_winograd4_min_tiles = 17;
  EXPECT_EQ(tile(tiles4_17, once, p), 2);
  EXPECT_EQ(tile(with_winograd4_from(saved, 257), once, p), 0);
  DeviceProfile channels4_257 = with_winograd4_from(saved, 1);
  channels4_257.conv_winograd4_min_channels = 257;
  EXPECT_EQ(tile(channels4_257, per_call, p), 2);
  Conv2dParams strided = p;
  strided.stride = 2;
  EXPECT_EQ(tile(with_winograd4_from(saved, 1), once, strided), 0);
  EXPECT_EQ(winograd_tile(with_winograd4_from(saved, 1), 256, 5, data.tx.shape(), p, once), 0);
  constexpr WinogradCall weight_grad = WinogradCall::WeightGradient;
  EXPECT_EQ(tile(tiles4_16, weight_grad, p), 2);  // 16 tiles, fewer than the 17 of a call's transform
  DeviceProfile grad_f2_off = tiles4_16;
  grad_f2_off.conv_winograd_weight_grad_min_channels = 0;
  EXPECT_EQ(tile(grad_f2_off, weight_grad, p), 0);
  grad_f2_off.conv_winograd4_min_tiles_per_call = 16;
  EXPECT_EQ(tile(grad_f2_off, weight_grad, p), 4);
  DeviceProfile forward_only = with_winograd_from(saved, 1);
  forward_only.conv_winograd_weight_grad_min_channels = 0;
  EXPECT_TRUE(winograd_applies(forward_only, WinogradPass::Forward, 256, 3, p));
  EXPECT_FALSE(winograd_applies(forward_only, WinogradPass::WeightGradient, 256, 3, p));

  const auto run = [&](int min_channels) {
    ctx.set_profile(with_winograd_from(saved, min_channels));
    return conv2d_forward(ctx, data.tx, data.tw, &data.tb, p, {&data.tdy, true}).to_host(ctx);
  };
  const std::vector<float> columns = run(0), winograd = run(1);
  ctx.set_profile(with_winograd4_from(saved, 1));
  const std::vector<float> winograd4 = conv2d_forward(ctx, data.tx, data.tw, &data.tb, p, {&data.tdy, true}).to_host(ctx);
  ctx.set_profile(tiles_50);  // too few tiles for the transform in the call: the column path
  EXPECT_EQ(conv2d_forward(ctx, data.tx, data.tw, &data.tb, p, {&data.tdy, true}).to_host(ctx), columns);
  const auto run_weight_grad = [&](int min_channels) {
    ctx.set_profile(with_winograd_from(saved, min_channels));
    return conv2d_backward_weights(ctx, data.tx, data.tdy, data.tw.shape(), false, p).weight.to_host(ctx);
  };
  const std::vector<float> dw_columns = run_weight_grad(0), dw_winograd = run_weight_grad(1);
  ctx.set_profile(with_winograd4_from(saved, 1));
  const std::vector<float> dw_winograd4 =
      conv2d_backward_weights(ctx, data.tx, data.tdy, data.tw.shape(), false, p).weight.to_host(ctx);
  ctx.set_profile(saved);
  EXPECT_NE(columns, winograd) << "the two paths gave bitwise the same result: one of them did not run";
  EXPECT_NE(winograd4, winograd) << "the two tiles gave bitwise the same result: one of them did not run";
  EXPECT_NE(dw_columns, dw_winograd) << "the weight gradient's two paths gave bitwise the same result";
  EXPECT_NE(dw_winograd4, dw_winograd) << "the weight gradient's two tiles gave bitwise the same result";
  const std::vector<double> dw_want = reference::conv2d_backward_weights(d, data.x, data.dy);
  EXPECT_TRUE(testing::all_close(dw_winograd, dw_want, atol_for(d.oh() * d.ow()), kRtol));
  EXPECT_TRUE(testing::all_close(dw_winograd4, dw_want, atol_for(d.oh() * d.ow()), kRtol));
  EXPECT_TRUE(testing::all_close(dw_columns, dw_want, atol_for(d.oh() * d.ow()), kRtol));
  std::vector<double> want = reference::conv2d_forward(d, data.x, data.w, &data.b);
  for (std::size_t i = 0; i < want.size(); ++i) want[i] = std::max(0.0, want[i] + data.dy[i]);
  EXPECT_TRUE(testing::all_close(winograd, want, atol_for(d.cin * 9), kRtol));
  EXPECT_TRUE(testing::all_close(winograd4, want, atol_for(d.cin * 9), kRtol));
  EXPECT_TRUE(testing::all_close(columns, want, atol_for(d.cin * 9), kRtol));

  // Transformed once, the kernels give the same result as the transform conv2d_forward makes.
  ctx.set_profile(with_winograd_from(saved, 1));
  Tensor y = Tensor::empty(ctx, data.tdy.shape());
  winograd_forward(ctx, data.tx, winograd_weights(ctx, data.tw), &data.tb, p, y, {&data.tdy, true});
  EXPECT_EQ(y.to_host(ctx), winograd);
  winograd_forward(ctx, data.tx, winograd_weights(ctx, data.tw, false, 4), &data.tb, p, y, {&data.tdy, true});
  EXPECT_EQ(y.to_host(ctx), winograd4);
  // Stores past the caches change no value.
  DeviceProfile streaming = with_winograd4_from(saved, 1);
  streaming.streaming_store_min_kib = 1;
  ctx.set_profile(streaming);
  EXPECT_EQ(conv2d_forward(ctx, data.tx, data.tw, &data.tb, p, {&data.tdy, true}).to_host(ctx), winograd4);
  EXPECT_EQ(conv2d_backward_weights(ctx, data.tx, data.tdy, data.tw.shape(), false, p).weight.to_host(ctx),
            dw_winograd4);
  ctx.set_profile(saved);
}

TEST(Conv2dWinograd, RejectsInvalidArgumentsBeforeEnqueueing) {
  Context& ctx = testing::device();
  const Tensor x = Tensor::zeros(ctx, {2, 3, 8, 8});
  const WinogradWeights u = winograd_weights(ctx, Tensor::zeros(ctx, {4, 3, 3, 3}));
  // Each element's row of U is padded to 16 floats (an odd number of cache lines).
  EXPECT_EQ(u.u.shape(), (Shape{4, 16, 16}));
  EXPECT_EQ(winograd_weights(ctx, Tensor::zeros(ctx, {4, 3, 3, 3}), true).u.shape(), (Shape{3, 16, 16}));
  EXPECT_EQ(winograd_weights(ctx, Tensor::zeros(ctx, {4, 33, 3, 3}), false, 4).u.shape(), (Shape{4, 36, 48}));
  Conv2dParams p;
  p.padding = 1;
  Tensor y = Tensor::zeros(ctx, {2, 4, 8, 8});
  const auto rejects = [](const std::function<void()>& f) { EXPECT_THROW(f(), Error); };
  rejects([&] { winograd_weights(ctx, Tensor::zeros(ctx, {4, 3, 5, 5})); });
  rejects([&] { winograd_weights(ctx, Tensor::zeros(ctx, {4, 27})); });
  rejects([&] { winograd_weights(ctx, Tensor::zeros(ctx, {4, 3, 3, 3}), false, 3); });
  rejects([&] { winograd_forward(ctx, Tensor::zeros(ctx, {2, 5, 8, 8}), u, nullptr, p, y); });
  Tensor wrong_y = Tensor::zeros(ctx, {2, 4, 8, 7});
  rejects([&] { winograd_forward(ctx, x, u, nullptr, p, wrong_y); });
  const Tensor bad_bias = Tensor::zeros(ctx, {3});
  rejects([&] { winograd_forward(ctx, x, u, &bad_bias, p, y); });
  const Tensor bad_residual = Tensor::zeros(ctx, {2, 4, 7, 8});
  rejects([&] { winograd_forward(ctx, x, u, nullptr, p, y, {&bad_residual, false}); });
  Conv2dParams strided = p;
  strided.stride = 2;
  rejects([&] { winograd_forward(ctx, x, u, nullptr, strided, y); });
  Conv2dParams unpadded;
  Tensor small_y = Tensor::zeros(ctx, {2, 4, 1, 1});
  rejects([&] { winograd_forward(ctx, Tensor::zeros(ctx, {2, 3, 2, 2}), u, nullptr, unpadded, small_y); });
  // The weight gradient: dy or dW of the wrong shape, a kernel other than 3x3, stride 2.
  Tensor dw = Tensor::zeros(ctx, {4, 3, 3, 3}), dw5 = Tensor::zeros(ctx, {4, 3, 5, 5});
  rejects([&] { winograd_backward_weights(ctx, x, Tensor::zeros(ctx, {2, 4, 8, 7}), p, dw); });
  rejects([&] { winograd_backward_weights(ctx, x, y, p, dw5); });
  Tensor dw_wrong_channels = Tensor::zeros(ctx, {4, 2, 3, 3});
  rejects([&] { winograd_backward_weights(ctx, x, y, p, dw_wrong_channels); });
  rejects([&] { winograd_backward_weights(ctx, x, y, strided, dw); });
  ctx.finish();
}

// Central differences of L = sum(forward(x, w, b) * g), all in double. L is linear in each of
// x, w and b, so the differences are exact up to rounding (~1e-13 here).
TEST(Conv2dReference, BackwardMatchesFiniteDifferences) {
  const Conv2dDims cases[] = {{2, 2, 9, 8, 3, 7, 7, 2, 3},
                              {2, 3, 5, 6, 2, 3, 3, 1, 1},
                              {2, 2, 7, 6, 3, 3, 3, 2, 1},
                              {2, 3, 5, 5, 2, 1, 1, 2, 0},
                              {2, 3, 4, 5, 2, 1, 1, 1, 0}};
  for (const Conv2dDims& d : cases) {
    SCOPED_TRACE("kernel " + std::to_string(d.kh) + "x" + std::to_string(d.kw) + " stride " + std::to_string(d.stride) +
                 " pad " + std::to_string(d.pad));
    const auto to_double = [](const std::vector<float>& v) { return std::vector<double>(v.begin(), v.end()); };
    std::vector<double> x = to_double(testing::random_vector(d.x_size(), 21));
    std::vector<double> w = to_double(testing::random_vector(d.w_size(), 22));
    std::vector<double> b = to_double(testing::random_vector(static_cast<std::size_t>(d.cout), 23));
    const std::vector<double> g = to_double(testing::random_vector(d.y_size(), 24));
    const auto loss = [&] {
      const auto y = reference::conv2d_forward(d, x, w, &b);
      double l = 0;
      for (std::size_t i = 0; i < y.size(); ++i) l += y[i] * g[i];
      return l;
    };
    const auto numeric = [&](std::vector<double>& v) {
      constexpr double h = 1e-3;
      std::vector<double> grad(v.size());
      for (std::size_t i = 0; i < v.size(); ++i) {
        const double saved = v[i];
        v[i] = saved + h;
        const double up = loss();
        v[i] = saved - h;
        grad[i] = (up - loss()) / (2 * h);
        v[i] = saved;
      }
      return grad;
    };
    const auto close = [](const std::vector<double>& a, const std::vector<double>& e) {
      return testing::all_close(std::vector<float>(a.begin(), a.end()), e, 1e-5, 1e-5);
    };
    EXPECT_TRUE(close(numeric(x), reference::conv2d_backward_data(d, g, w)));
    EXPECT_TRUE(close(numeric(w), reference::conv2d_backward_weights(d, x, g)));
    EXPECT_TRUE(close(numeric(b), reference::conv2d_backward_bias(d, g)));
  }
}

TEST(Conv2d, RejectsInvalidArgumentsBeforeEnqueueing) {
  Context& ctx = testing::device();
  const Tensor x = Tensor::zeros(ctx, {2, 3, 8, 8});
  const Tensor w = Tensor::zeros(ctx, {4, 3, 3, 3});
  const Tensor bias = Tensor::zeros(ctx, {4});
  Conv2dParams p;
  p.padding = 1;
  const Tensor dy = Tensor::zeros(ctx, {2, 4, 8, 8});
  const auto rejects = [](const std::function<void()>& f) { EXPECT_THROW(f(), Error); };

  // Shape mismatches: channels, ranks, bias, residual, dy, x_shape.
  rejects([&] { conv2d_forward(ctx, x, Tensor::zeros(ctx, {4, 2, 3, 3}), nullptr, p); });
  rejects([&] { conv2d_forward(ctx, x.view({6, 8, 8}), w, nullptr, p); });
  rejects([&] { conv2d_forward(ctx, x, w.view({4, 27}), nullptr, p); });
  const Tensor bad_bias = Tensor::zeros(ctx, {3});
  rejects([&] { conv2d_forward(ctx, x, w, &bad_bias, p); });
  const Tensor bad_residual = Tensor::zeros(ctx, {2, 4, 8, 7});
  rejects([&] { conv2d_forward(ctx, x, w, nullptr, p, {&bad_residual, true}); });
  rejects([&] { conv2d_backward_data(ctx, Tensor::zeros(ctx, {2, 4, 7, 8}), w, x.shape(), p); });
  rejects([&] { conv2d_backward_data(ctx, dy, w, {2, 4, 8, 8}, p); });
  rejects([&] { conv2d_backward_weights(ctx, x, Tensor::zeros(ctx, {1, 4, 8, 8}), w.shape(), true, p); });
  rejects([&] { conv2d_backward_weights(ctx, x, dy, {4, 3, 3}, false, p); });

  // Empty tensors.
  rejects([&] { conv2d_forward(ctx, Tensor::zeros(ctx, {0, 3, 8, 8}), w, nullptr, p); });
  rejects([&] { conv2d_forward(ctx, x, Tensor::zeros(ctx, {0, 3, 3, 3}), nullptr, p); });
  rejects([&] { conv2d_backward_data(ctx, dy, w, {2, 3, 0, 8}, p); });

  // Bad parameters: stride 0, negative padding, a kernel larger than the padded input.
  for (const auto& [stride, padding] : {std::pair{0, 1}, std::pair{-1, 1}, std::pair{1, -1}}) {
    Conv2dParams bad;
    bad.stride = stride;
    bad.padding = padding;
    rejects([&] { conv2d_forward(ctx, x, w, nullptr, bad); });
    rejects([&] { conv2d_backward_data(ctx, dy, w, x.shape(), bad); });
    rejects([&] { conv2d_backward_weights(ctx, x, dy, w.shape(), false, bad); });
  }
  rejects([&] { conv2d_forward(ctx, Tensor::zeros(ctx, {1, 3, 2, 8}), w, nullptr, Conv2dParams{}); });
  ctx.finish();
}

}  // namespace

}  // namespace rayonet

namespace rayonet {

namespace {

// The device time of one kernel so far, from the profiler's totals (the queue finished).
double kernel_ms(Context& ctx, const std::string& name) {
  ctx.finish();
  ctx.profiler().collect();
  for (const ProfileEntry& e : ctx.profiler().entries())
    if (e.name == name) return e.total_ms;
  return 0.0;
}

}  // namespace

// Device time and bandwidth of the column kernels at ResNet-18's training shapes (224 px,
// B = 8), each pass's column kernel timed by profiling events, next to clEnqueueCopyBuffer of
// the column matrix in the same run; run with --gtest_also_run_disabled_tests. Bytes moved:
// the columns written (or read, by col2im) and the input read (written) once.
TEST(Conv2d, DISABLED_ColumnKernelThroughput) {
  Context ctx("", ContextOptions{"", true});
  ctx.set_profile(with_winograd_from(ctx.profile(), 0));  // every pass through its column kernel
  struct Layer {
    const char* role;
    std::int64_t cin, size, kernel;
    int stride, pad;
  };
  const Layer layers[] = {{"conv1", 3, 224, 7, 2, 3},       {"layer1", 64, 56, 3, 1, 1},
                          {"layer2.0", 64, 56, 3, 2, 1},    {"layer2", 128, 28, 3, 1, 1},
                          {"layer2 down", 64, 56, 1, 2, 0}, {"layer3.0", 128, 28, 3, 2, 1},
                          {"layer3", 256, 14, 3, 1, 1},     {"layer3 down", 128, 28, 1, 2, 0},
                          {"layer4.0", 256, 14, 3, 2, 1},   {"layer4", 512, 7, 3, 1, 1},
                          {"layer4 down", 256, 14, 1, 2, 0},
                          // 1x1 stride-1 convs run im2col_panels in the forward only: the image's
                          // normalisation and conv_local's projections of f0 and layer1..3.
                          {"normalize", 3, 224, 1, 1, 0},   {"local f0", 64, 112, 1, 1, 0},
                          {"local l1", 64, 56, 1, 1, 0},    {"local l2", 128, 28, 1, 1, 0},
                          {"local l3", 256, 14, 1, 1, 0}};
  const std::int64_t n = 8, cout = 64;  // Cout changes the GEMMs, not the column kernels
  const int reps = 5;
  for (const Layer& l : layers) {
    const std::int64_t out = conv2d_output_size(l.size, l.kernel, l.stride, l.pad), p = out * out;
    const std::int64_t k = l.cin * l.kernel * l.kernel, x_floats = n * l.cin * l.size * l.size;
    const Tensor x = Tensor::from_host(ctx, {n, l.cin, l.size, l.size}, testing::fast_random_vector(static_cast<std::size_t>(x_floats), 60));
    const Tensor w = Tensor::from_host(ctx, {cout, l.cin, l.kernel, l.kernel},
                                       testing::fast_random_vector(static_cast<std::size_t>(cout * k), 61));
    const Tensor dy = Tensor::from_host(ctx, {n, cout, out, out}, testing::fast_random_vector(static_cast<std::size_t>(n * cout * p), 62));
    const Tensor a = Tensor::empty(ctx, {n * k * p}), b = Tensor::empty(ctx, {n * k * p});
    Conv2dParams params;
    params.stride = l.stride;
    params.padding = l.pad;
    const bool strided_1x1 = l.kernel == 1 && l.stride > 1;
    const PanelLayout row_panels = gemm_panel_layout(1, k);
    const std::int64_t padded_k = row_panels.panels * row_panels.width;
    // (pass, kernel, floats moved)
    const std::vector<std::tuple<std::function<void()>, std::string, double>> passes = {
        {[&] { conv2d_forward(ctx, x, w, nullptr, params); }, "im2col_panels",
         static_cast<double>(gemm_panel_layout(k, p).floats() * n + x_floats)},
        {[&] { conv2d_backward_weights(ctx, x, dy, w.shape(), false, params); },
         strided_1x1 ? "im2col_rows" : "im2col_rows_panels",
         static_cast<double>((strided_1x1 ? n * p * k : n * p * padded_k) + x_floats)},
        {[&] { conv2d_backward_data(ctx, dy, w, x.shape(), params); }, "col2im",
         static_cast<double>(n * k * p + x_floats)},
        {[&] { ctx.copy(a.buffer(), b.buffer()); }, "[copy]", 2.0 * static_cast<double>(n * k * p)}};
    for (const auto& [pass, name, floats] : passes) {
      if (l.kernel == 1 && l.stride == 1 && name != "im2col_panels" && name != "[copy]") continue;
      pass();  // warm-up (and the kernels' first build)
      std::vector<double> ms;
      for (int r = 0; r < reps; ++r) {
        const double before = kernel_ms(ctx, name);
        pass();
        ms.push_back(kernel_ms(ctx, name) - before);
      }
      std::sort(ms.begin(), ms.end());
      const double median = ms[reps / 2];
      std::printf("%-12s %dx%d/%d %3lldx%3lld  %-19s %8.2f ms  %6.2f GB/s\n", l.role, static_cast<int>(l.kernel),
                  static_cast<int>(l.kernel), l.stride, static_cast<long long>(l.cin), static_cast<long long>(l.size),
                  name.c_str(), median, floats * 4 / (median * 1e6));
    }
  }
}

}  // namespace rayonet
