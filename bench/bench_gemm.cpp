// GEMM benchmarks: our gemm against OpenBLAS cblas_sgemm on the shapes the model runs.
#include <cblas.h>

#include <algorithm>

#include "bench/harness.hpp"
#include "core/ops/gemm.hpp"

namespace rayonet::bench {

namespace {

struct GemmBenchShape {
  const char* role;
  int m, n, k;
  bool ta, tb;
};

// The decoder's inference product with zero skipping, y = a W^T for a ReLU output a whose
// columns are mostly dead, as the trained model's are: 30% of the columns live (seeded), and
// in a live column half the entries zero, so nearly every 8-row tile of it holds a nonzero.
// FLOPs are those done (the mask's set share of the dense product). The reference is OpenBLAS
// on the same work: a's live columns gathered into a dense matrix (not timed), times the
// matching rows of W^T.
BenchResult masked_benchmark(Context& ctx, const BenchOptions& options) {
  const int m = options.quick ? 1024 : 16384, n = 256, k = 256;
  std::vector<float> av = random_vector(static_cast<std::size_t>(m) * k, 3);
  const std::vector<float> wv = random_vector(static_cast<std::size_t>(n) * k, 4);
  const std::vector<float> live_draw = random_vector(static_cast<std::size_t>(k), 5);
  const auto is_live = [&](int c) { return live_draw[static_cast<std::size_t>(c)] < -0.4f; };  // P = 0.3
  std::vector<int> live;
  for (int c = 0; c < k; ++c)
    if (is_live(c)) live.push_back(c);
  for (int r = 0; r < m; ++r)
    for (int c = 0; c < k; ++c) {
      float& v = av[static_cast<std::size_t>(r) * k + c];
      v = is_live(c) ? std::max(v, 0.0f) : 0.0f;
    }
  const int kl = static_cast<int>(live.size());
  std::vector<float> a_live(static_cast<std::size_t>(m) * kl), w_live(static_cast<std::size_t>(n) * kl);
  for (int r = 0; r < m; ++r)
    for (int j = 0; j < kl; ++j) a_live[static_cast<std::size_t>(r) * kl + j] = av[static_cast<std::size_t>(r) * k + live[j]];
  for (int o = 0; o < n; ++o)
    for (int j = 0; j < kl; ++j) w_live[static_cast<std::size_t>(o) * kl + j] = wv[static_cast<std::size_t>(o) * k + live[j]];
  std::vector<float> cv(static_cast<std::size_t>(m) * n, 0.0f);

  Tensor a = Tensor::from_host(ctx, {m, k}, av);
  const PackedB w = gemm_pack_b(ctx, Transpose::Yes, Tensor::from_host(ctx, {n, k}, wv));
  Tensor c = Tensor::zeros(ctx, {m, n});
  const NonzeroMask mask = nonzero_mask(ctx, a);

  BenchResult r;
  r.group = "gemm";
  r.name = "decoder fc (inference, zeros skipped) " + std::to_string(m) + "x" + std::to_string(n) + "x" +
           std::to_string(k) + " NT, " + std::to_string(kl) + " live columns";
  r.flops = 2.0 * m * n * k * mask.set_fraction(ctx);
  r.reference = "openblas sgemm, live columns";
  time_against_reference(
      r, ctx, [&] { gemm(ctx, Transpose::No, 1.0f, a, w, 0.0f, c, {}, &mask); },
      [&] {
        cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, m, n, kl, 1.0f, a_live.data(), kl, w_live.data(), kl,
                    0.0f, cv.data(), n);
      },
      options);
  return r;
}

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
    r.reference = "openblas sgemm";
    time_against_reference(
        r, ctx, [&] { gemm(ctx, ta, tb, 1.0f, a, b, 0.0f, c); },
        [&] {
          cblas_sgemm(CblasRowMajor, s.ta ? CblasTrans : CblasNoTrans, s.tb ? CblasTrans : CblasNoTrans, s.m, s.n, s.k,
                      1.0f, av.data(), s.ta ? s.m : s.k, bv.data(), s.tb ? s.k : s.n, 0.0f, cv.data(), s.n);
        },
        options);
    out.push_back(r);
  }
  out.push_back(masked_benchmark(ctx, options));
  return out;
}

}  // namespace rayonet::bench
