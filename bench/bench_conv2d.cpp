// Conv2d benchmarks: our conv2d passes against OpenBLAS on the ResNet-18 encoder's shapes at
// batch 8. The reference does what our GEMM path does, on the host: im2col (col2im for the
// data gradient) per image and cblas_sgemm; a 1x1 stride-1 conv is a plain sgemm. Rows marked
// winograd time our Winograd path (core/ops/conv2d_winograd.hpp) against that same reference.
#include <cblas.h>

#include <algorithm>
#include <functional>
#include <string>

#include "bench/harness.hpp"
#include "core/ops/conv2d.hpp"
#include "core/ops/conv2d_winograd.hpp"

namespace rayonet::bench {

namespace {

struct ConvBenchShape {
  const char* role;
  int n, cin, size, cout, kernel, stride, pad;  // square inputs and kernels
};

// Host geometry of one shape, and the per-image host reference passes.
struct HostConv {
  ConvBenchShape s;
  int out, k, p;  // output size, GEMM depth Cin * KH * KW, output pixels per image
  explicit HostConv(const ConvBenchShape& shape)
      : s(shape),
        out(static_cast<int>(conv2d_output_size(shape.size, shape.kernel, shape.stride, shape.pad))),
        k(shape.cin * shape.kernel * shape.kernel),
        p(out * out) {}
  bool direct() const { return s.kernel == 1 && s.stride == 1 && s.pad == 0; }
  std::size_t x_image() const { return static_cast<std::size_t>(s.cin) * s.size * s.size; }
  std::size_t y_image() const { return static_cast<std::size_t>(s.cout) * p; }

  // Output columns [lo, hi) of tap kw read inside the input row; the others read padding.
  void valid_columns(int kw, int& lo, int& hi) const {
    lo = std::clamp((s.pad - kw + s.stride - 1) / s.stride, 0, out);
    hi = s.size - 1 + s.pad - kw < 0 ? 0 : std::clamp((s.size - 1 + s.pad - kw) / s.stride + 1, lo, out);
  }
  // Row by row, with the padding split off, so the inner copy has no branches.
  void im2col(const float* x, float* col) const {
    for (int r = 0; r < k; ++r) {
      const int kw = r % s.kernel, kh = (r / s.kernel) % s.kernel, c = r / (s.kernel * s.kernel);
      int lo, hi;
      valid_columns(kw, lo, hi);
      for (int oh = 0; oh < out; ++oh) {
        const int h = oh * s.stride - s.pad + kh;
        float* dst = col + (static_cast<std::size_t>(r) * out + oh) * out;
        if (h < 0 || h >= s.size) {
          std::fill(dst, dst + out, 0.0f);
          continue;
        }
        const float* src = x + (static_cast<std::size_t>(c) * s.size + h) * s.size - s.pad + kw;
        std::fill(dst, dst + lo, 0.0f);
        for (int ow = lo; ow < hi; ++ow) dst[ow] = src[ow * s.stride];
        std::fill(dst + hi, dst + out, 0.0f);
      }
    }
  }
  // The transpose of im2col: dx += each column entry at its input pixel.
  void col2im(const float* col, float* dx) const {
    std::fill(dx, dx + x_image(), 0.0f);
    for (int r = 0; r < k; ++r) {
      const int kw = r % s.kernel, kh = (r / s.kernel) % s.kernel, c = r / (s.kernel * s.kernel);
      int lo, hi;
      valid_columns(kw, lo, hi);
      for (int oh = 0; oh < out; ++oh) {
        const int h = oh * s.stride - s.pad + kh;
        if (h < 0 || h >= s.size) continue;
        const float* src = col + (static_cast<std::size_t>(r) * out + oh) * out;
        float* dst = dx + (static_cast<std::size_t>(c) * s.size + h) * s.size - s.pad + kw;
        for (int ow = lo; ow < hi; ++ow) dst[ow * s.stride] += src[ow];
      }
    }
  }

  void forward(const float* x, const float* w, float* col, float* y) const {
    for (int i = 0; i < s.n; ++i) {
      const float* b = x + i * x_image();
      if (!direct()) {
        im2col(b, col);
        b = col;
      }
      cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, s.cout, p, k, 1.0f, w, k, b, p, 0.0f, y + i * y_image(),
                  p);
    }
  }
  void backward_data(const float* dy, const float* w, float* col, float* dx) const {
    for (int i = 0; i < s.n; ++i) {
      float* c = direct() ? dx + i * x_image() : col;
      cblas_sgemm(CblasRowMajor, CblasTrans, CblasNoTrans, k, p, s.cout, 1.0f, w, k, dy + i * y_image(), p, 0.0f, c, p);
      if (!direct()) col2im(col, dx + i * x_image());
    }
  }
  void backward_weights(const float* x, const float* dy, float* col, float* dw) const {
    for (int i = 0; i < s.n; ++i) {
      const float* b = x + i * x_image();
      if (!direct()) {
        im2col(b, col);
        b = col;
      }
      cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, s.cout, k, p, 1.0f, dy + i * y_image(), p, b, p,
                  i == 0 ? 0.0f : 1.0f, dw, k);
    }
  }
};

std::string describe(const ConvBenchShape& s, int out) {
  return std::string(s.role) + " " + std::to_string(s.kernel) + "x" + std::to_string(s.kernel) + "/" +
         std::to_string(s.stride) + " " + std::to_string(s.cin) + "->" + std::to_string(s.cout) + " " +
         std::to_string(s.size) + (out != s.size ? "->" + std::to_string(out) : "") + " n" + std::to_string(s.n);
}

}  // namespace

std::vector<BenchResult> conv2d_benchmarks(Context& ctx, const BenchOptions& options) {
  std::vector<ConvBenchShape> shapes = {
      {"conv1", 8, 3, 224, 64, 7, 2, 3},         {"layer1", 8, 64, 56, 64, 3, 1, 1},
      {"layer2.0", 8, 64, 56, 128, 3, 2, 1},     {"layer2", 8, 128, 28, 128, 3, 1, 1},
      {"layer2 down", 8, 64, 56, 128, 1, 2, 0},  {"layer3.0", 8, 128, 28, 256, 3, 2, 1},
      {"layer3", 8, 256, 14, 256, 3, 1, 1},      {"layer3 down", 8, 128, 28, 256, 1, 2, 0},
      {"layer4.0", 8, 256, 14, 512, 3, 2, 1},    {"layer4", 8, 512, 7, 512, 3, 1, 1},
      {"layer4 down", 8, 256, 14, 512, 1, 2, 0}, {"conv_local", 8, 512, 112, 256, 1, 1, 0},
  };
  // The eval forward's convolutions: one image, every convolution of the trunk (conv_local's
  // projections are GEMMs there, in the gemm group).
  const std::vector<ConvBenchShape> inference = {
      {"conv1", 1, 3, 224, 64, 7, 2, 3},          {"layer1", 1, 64, 56, 64, 3, 1, 1},
      {"layer2.0", 1, 64, 56, 128, 3, 2, 1},      {"layer2", 1, 128, 28, 128, 3, 1, 1},
      {"layer2 down", 1, 64, 56, 128, 1, 2, 0},   {"layer3.0", 1, 128, 28, 256, 3, 2, 1},
      {"layer3", 1, 256, 14, 256, 3, 1, 1},       {"layer3 down", 1, 128, 28, 256, 1, 2, 0},
      {"layer4.0", 1, 256, 14, 512, 3, 2, 1},     {"layer4", 1, 512, 7, 512, 3, 1, 1},
      {"layer4 down", 1, 256, 14, 512, 1, 2, 0},
  };
  if (options.quick) shapes = {{"quick", 2, 16, 14, 16, 3, 1, 1}};
  const std::size_t trained = shapes.size();  // the rest time the forward only
  if (!options.quick) shapes.insert(shapes.end(), inference.begin(), inference.end());

  std::vector<BenchResult> out;
  for (std::size_t i = 0; i < shapes.size(); ++i) {
    const ConvBenchShape& s = shapes[i];
    const HostConv host(s);
    const auto xv = random_vector(host.x_image() * s.n, 1);
    const auto wv = random_vector(static_cast<std::size_t>(s.cout) * host.k, 2);
    const auto dyv = random_vector(host.y_image() * s.n, 3);
    std::vector<float> col(static_cast<std::size_t>(host.k) * host.p), result(std::max(xv.size(), dyv.size())),
        dw(wv.size());
    const Tensor x = Tensor::from_host(ctx, {s.n, s.cin, s.size, s.size}, xv);
    const Tensor w = Tensor::from_host(ctx, {s.cout, s.cin, s.kernel, s.kernel}, wv);
    const Tensor dy = Tensor::from_host(ctx, {s.n, s.cout, host.out, host.out}, dyv);
    Conv2dParams params;
    params.stride = s.stride;
    params.padding = s.pad;

    // Rows that run by Winograd say so; their FLOPs are still the direct convolution's (the
    // reference's work), which Winograd's products do with 2.25x fewer multiply-adds.
    const auto row = [&](const char* group, bool winograd, const std::function<void()>& ours,
                         const std::function<void()>& ref) {
      BenchResult r;
      r.group = group;
      r.name = describe(s, host.out) + (winograd ? " winograd" : "");
      r.flops = 2.0 * s.n * s.cout * host.k * host.p;
      r.reference = host.direct() ? "openblas sgemm" : "host im2col + openblas sgemm";
      time_against_reference(r, ctx, ours, ref, options);
      out.push_back(r);
    };
    const DeviceProfile& profile = ctx.profile();
    Conv2dParams data_as_forward = params;  // a stride-1 data gradient runs as this forward
    data_as_forward.padding = s.kernel - 1 - s.pad;
    row(
        "conv2d_forward", winograd_tile(profile, s.cin, s.kernel, x.shape(), params, WinogradCall::ForwardTransformedPerCall) != 0,
        [&] { conv2d_forward(ctx, x, w, nullptr, params); },
        [&] { host.forward(xv.data(), wv.data(), col.data(), result.data()); });
    if (i >= trained) continue;
    row(
        "conv2d_bwd_data", winograd_tile(profile, s.cout, s.kernel, dy.shape(), data_as_forward,
                      WinogradCall::ForwardTransformedPerCall) != 0,
        [&] { conv2d_backward_data(ctx, dy, w, x.shape(), params); },
        [&] { host.backward_data(dyv.data(), wv.data(), col.data(), result.data()); });
    row(
        "conv2d_bwd_wgrad", winograd_tile(profile, s.cin, s.kernel, x.shape(), params, WinogradCall::WeightGradient) != 0,
        [&] { conv2d_backward_weights(ctx, x, dy, w.shape(), false, params); },
        [&] { host.backward_weights(xv.data(), dyv.data(), col.data(), dw.data()); });
  }
  return out;
}

}  // namespace rayonet::bench
