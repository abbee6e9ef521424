// GEMM benchmarks: our gemm against OpenBLAS cblas_sgemm on the shapes the model runs.
#include <cblas.h>

#include "bench/harness.hpp"
#include "core/ops/gemm.hpp"

namespace rayonet::bench {

namespace {

struct GemmBenchShape {
  const char* role;
  int m, n, k;
  bool ta, tb;
};

}  // namespace

std::vector<BenchResult> gemm_benchmarks(Context& ctx, const BenchOptions& options) {
  // The model's shapes: mixer/decoder layers in training and inference (y = x W^T), the
  // gradient to their inputs (dX = dY W), the weight gradient (dW = dY^T X), and the local
  // map's projections in inference (pixels as rows: l^T W_i^T of f0 and layer1..3).
  std::vector<GemmBenchShape> shapes = {
      {"mixer fc_geo1 (train)", 65536, 256, 258, false, true},
      {"decoder fc (train)", 65536, 256, 256, false, true},
      {"decoder fc (inference)", 16384, 256, 256, false, true},
      {"input gradient", 65536, 256, 256, false, false},
      {"weight gradient", 256, 256, 65536, true, false},
      {"local f0 projection", 12544, 256, 64, true, true},
      {"local layer1 projection", 3136, 256, 64, true, true},
      {"local layer2 projection", 784, 256, 128, true, true},
      {"local layer3 projection", 196, 256, 256, true, true},
  };
  if (options.quick) shapes = {{"decoder fc (quick)", 1024, 256, 256, false, true}};

  std::vector<BenchResult> out;
  for (const auto& s : shapes) {
    const auto av = random_vector(static_cast<std::size_t>(s.m) * s.k, 1);
    const auto bv = random_vector(static_cast<std::size_t>(s.k) * s.n, 2);
    std::vector<float> cv(static_cast<std::size_t>(s.m) * s.n, 0.0f);
    Tensor a = Tensor::from_host(ctx, s.ta ? Shape{s.k, s.m} : Shape{s.m, s.k}, av);
    Tensor b = Tensor::from_host(ctx, s.tb ? Shape{s.n, s.k} : Shape{s.k, s.n}, bv);
    Tensor c = Tensor::zeros(ctx, {s.m, s.n});
    const Transpose ta = s.ta ? Transpose::Yes : Transpose::No, tb = s.tb ? Transpose::Yes : Transpose::No;

    BenchResult r;
    r.group = "gemm";
    r.name = std::string(s.role) + " " + std::to_string(s.m) + "x" + std::to_string(s.n) + "x" + std::to_string(s.k) +
             " " + (s.ta ? "T" : "N") + (s.tb ? "T" : "N");
    r.flops = 2.0 * s.m * s.n * s.k;
    const Timing ours = time_median(
        [&] {
          gemm(ctx, ta, tb, 1.0f, a, b, 0.0f, c);
          ctx.finish();
        },
        options);
    r.ours_ms = ours.median_ms;
    r.ours_spread = ours.spread;
    r.reference = "openblas sgemm";
    r.reference_ms = time_median(
                         [&] {
                           cblas_sgemm(CblasRowMajor, s.ta ? CblasTrans : CblasNoTrans, s.tb ? CblasTrans : CblasNoTrans,
                                       s.m, s.n, s.k, 1.0f, av.data(), s.ta ? s.m : s.k, bv.data(), s.tb ? s.k : s.n,
                                       0.0f, cv.data(), s.n);
                         },
                         options)
                         .median_ms;
    out.push_back(r);
  }
  return out;
}

}  // namespace rayonet::bench
