#include "core/tune/model_families.hpp"

#include <memory>
#include <random>
#include <string>

#include "core/ops/batchnorm.hpp"
#include "core/ops/cbn.hpp"
#include "core/ops/gemm.hpp"

namespace rayonet::tune {

namespace {

Tensor random_tensor(Context& ctx, const Shape& shape, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> dist(-1.0f, 1.0f);
  std::vector<float> v(static_cast<std::size_t>(shape_numel(shape)));
  for (float& x : v) x = dist(rng);
  return Tensor::from_host(ctx, shape, v);
}

std::string dims(std::int64_t m, std::int64_t n, std::int64_t k) {
  return std::to_string(m) + "x" + std::to_string(n) + "x" + std::to_string(k);
}

// C = op(A) op(B) of the tensor form (B packed per call, or read in place, as the op decides).
TuneCase product_case(Context& ctx, const std::string& role, std::int64_t m, std::int64_t n, std::int64_t k,
                      Transpose ta, Transpose tb) {
  const bool a_t = ta == Transpose::Yes, b_t = tb == Transpose::Yes;
  auto a = std::make_shared<Tensor>(random_tensor(ctx, a_t ? Shape{k, m} : Shape{m, k}, 1));
  auto b = std::make_shared<Tensor>(random_tensor(ctx, b_t ? Shape{n, k} : Shape{k, n}, 2));
  auto c = std::make_shared<Tensor>(Tensor::zeros(ctx, {m, n}));
  const std::string name = role + " " + dims(m, n, k) + " " + (a_t ? "T" : "N") + (b_t ? "T" : "N");
  return {name, [&ctx, a, b, c, ta, tb] { gemm(ctx, ta, tb, 1.0f, *a, *b, 0.0f, *c); },
          [&ctx, c] { return c->to_host(ctx); }};
}

// A convolution's forward product as conv2d runs it: weights [cout, K] times im2col columns
// already in the GEMM's panel layout ([K, P]).
TuneCase conv_case(Context& ctx, const std::string& role, std::int64_t cout, std::int64_t p, std::int64_t k) {
  const PanelLayout layout = gemm_panel_layout(k, p);
  auto w = std::make_shared<Tensor>(random_tensor(ctx, {cout, k}, 3));
  auto panels = std::make_shared<Tensor>(random_tensor(ctx, {layout.floats()}, 4));
  auto y = std::make_shared<Tensor>(Tensor::zeros(ctx, {cout, p}));
  GemmShape s;
  s.m = cout;
  s.n = p;
  s.k = k;
  return {role + " " + dims(cout, p, k) + " NN (panels)",
          [&ctx, w, panels, y, s] {
            gemm_strided_batched_panels(ctx, s, {&w->buffer(), 0, s.k}, 0, panels->buffer(), 0, 0,
                                        {&y->buffer(), 0, s.n}, 0, 1);
          },
          [&ctx, y] { return y->to_host(ctx); }};
}

// gemm_tiled with its 8-row tiles in passes of pass_rows rows.
Candidate tiled_candidate(int pass_rows) {
  return {"gemm_tiled, passes of " + std::to_string(pass_rows) + " rows",
          {{"gemm_local", 0}, {"gemm_pass_rows", pass_rows}}};
}

Candidate gemm_local_candidate(int mwg, int nwg, int kwg, int mdimc, int ndimc) {
  return {"gemm_local " + std::to_string(mwg) + "x" + std::to_string(nwg) + " k" + std::to_string(kwg) + " groups " +
              std::to_string(ndimc) + "x" + std::to_string(mdimc),
          {{"gemm_local", 1},
           {"gemm_mwg", mwg},
           {"gemm_nwg", nwg},
           {"gemm_kwg", kwg},
           {"gemm_mdimc", mdimc},
           {"gemm_ndimc", ndimc}}};
}

Candidate norm_candidate(int vec, int rows_per_item, int tile, int local) {
  return {"norm vec " + std::to_string(vec) + " rows " + std::to_string(rows_per_item) + " tile " +
              std::to_string(tile) + " local " + std::to_string(local),
          {{"norm_vec", vec}, {"norm_rows_per_item", rows_per_item}, {"norm_tile", tile}, {"norm_local", local}}};
}

// CBN over B images of T rays, C channels: train forward (statistics and the ReLU'd output),
// train backward, or eval forward with fixed running statistics.
enum class CbnPass { TrainForward, TrainBackward, EvalForward };

TuneCase cbn_case(Context& ctx, CbnPass pass, std::int64_t images, std::int64_t rays, std::int64_t channels) {
  struct Inputs {
    Tensor x, gamma, beta, out, dout, dx, dgamma, dbeta;
    BatchNormState state;
    BatchNormSaved saved;
  };
  const std::int64_t rows = images * rays;
  auto in = std::make_shared<Inputs>();
  in->x = random_tensor(ctx, {rows, channels}, 5);
  in->gamma = random_tensor(ctx, {images, channels}, 6);
  in->beta = random_tensor(ctx, {images, channels}, 7);
  in->out = Tensor::zeros(ctx, {rows, channels});
  in->state = BatchNormState::create(ctx, channels);
  const BatchNormMode mode = pass == CbnPass::EvalForward ? BatchNormMode::Eval : BatchNormMode::Train;
  cbn_forward(ctx, in->x, in->gamma, in->beta, in->state, mode, true, in->out, in->saved);
  std::string name = "decoder cbn " + std::to_string(rows) + "x" + std::to_string(channels) + " (" +
                     std::to_string(images) + " images) ";
  if (pass == CbnPass::TrainBackward) {
    in->dout = random_tensor(ctx, {rows, channels}, 8);
    in->dx = Tensor::zeros(ctx, {rows, channels});
    in->dgamma = Tensor::zeros(ctx, {images, channels});
    in->dbeta = Tensor::zeros(ctx, {images, channels});
    return {name + "backward (train)",
            [&ctx, in] {
              cbn_backward(ctx, in->dout, in->x, in->gamma, in->beta, in->saved, true, in->dx, in->dgamma, in->dbeta);
            },
            [&ctx, in] {
              std::vector<float> out = in->dx.to_host(ctx), dgamma = in->dgamma.to_host(ctx);
              out.insert(out.end(), dgamma.begin(), dgamma.end());
              return out;
            }};
  }
  return {name + (mode == BatchNormMode::Train ? "forward (train)" : "forward (inference)"),
          [&ctx, in, mode] { cbn_forward(ctx, in->x, in->gamma, in->beta, in->state, mode, true, in->out, in->saved); },
          [&ctx, in] { return in->out.to_host(ctx); }};
}

// BatchNorm2d of an encoder map [N, C, H, W] in train mode: forward, or backward to dx.
TuneCase batchnorm2d_case(Context& ctx, bool backward, std::int64_t n, std::int64_t c, std::int64_t hw) {
  struct Inputs {
    Tensor x, gamma, beta, out, dout, dx, dgamma, dbeta;
    BatchNormState state;
    BatchNormSaved saved;
  };
  auto in = std::make_shared<Inputs>();
  in->x = random_tensor(ctx, {n, c, hw, hw}, 9);
  in->gamma = random_tensor(ctx, {c}, 10);
  in->beta = random_tensor(ctx, {c}, 11);
  in->out = Tensor::zeros(ctx, {n, c, hw, hw});
  in->state = BatchNormState::create(ctx, c);
  batchnorm2d_forward(ctx, in->x, &in->gamma, &in->beta, in->state, BatchNormMode::Train, in->out, in->saved);
  const std::string name = "encoder batchnorm2d " + std::to_string(n) + "x" + std::to_string(c) + "x" +
                           std::to_string(hw) + "x" + std::to_string(hw);
  if (!backward)
    return {name + " forward (train)",
            [&ctx, in] {
              batchnorm2d_forward(ctx, in->x, &in->gamma, &in->beta, in->state, BatchNormMode::Train, in->out,
                                  in->saved);
            },
            [&ctx, in] { return in->out.to_host(ctx); }};
  in->dout = random_tensor(ctx, {n, c, hw, hw}, 12);
  in->dx = Tensor::zeros(ctx, {n, c, hw, hw});
  in->dgamma = Tensor::zeros(ctx, {c});
  in->dbeta = Tensor::zeros(ctx, {c});
  return {name + " backward (train)",
          [&ctx, in] {
            batchnorm2d_backward(ctx, in->dout, in->x, &in->gamma, in->saved, in->dx, &in->dgamma, &in->dbeta);
          },
          [&ctx, in] { return in->dx.to_host(ctx); }};
}

}  // namespace

Family gemm_family(Context& ctx, bool quick) {
  Family f;
  f.name = "gemm";
  const Transpose N = Transpose::No, T = Transpose::Yes;
  if (quick) {
    f.cases = {product_case(ctx, "decoder fc", 4096, 256, 256, N, T),
               conv_case(ctx, "encoder layer1 conv", 64, 3136, 576)};
    f.candidates = {tiled_candidate(8), tiled_candidate(2), gemm_local_candidate(64, 64, 16, 16, 16),
                    gemm_local_candidate(64, 64, 16, 8, 8)};
  } else {
    // The mixer and decoder layers in training and inference (y = x W^T), the gradient to
    // their inputs and the weight gradient (bench_gemm's shapes), and the encoder's
    // convolutions per image at 224 x 224 (conv1, a layer1 3x3, a layer3 3x3).
    f.cases = {product_case(ctx, "decoder fc (train)", 65536, 256, 256, N, T),
               product_case(ctx, "decoder fc (inference)", 16384, 256, 256, N, T),
               product_case(ctx, "input gradient", 65536, 256, 256, N, N),
               product_case(ctx, "weight gradient", 256, 256, 65536, T, N),
               conv_case(ctx, "encoder conv1", 64, 12544, 147),
               conv_case(ctx, "encoder layer1 conv", 64, 3136, 576),
               conv_case(ctx, "encoder layer3 conv", 256, 196, 2304)};
    f.candidates = {tiled_candidate(8), tiled_candidate(4), tiled_candidate(2), tiled_candidate(1),
                    gemm_local_candidate(64, 64, 16, 16, 16),
                    gemm_local_candidate(32, 32, 16, 8, 8), gemm_local_candidate(64, 64, 32, 8, 8),
                    gemm_local_candidate(128, 64, 16, 16, 16), gemm_local_candidate(32, 32, 32, 4, 4),
                    gemm_local_candidate(64, 64, 16, 4, 4)};
  }
  return f;
}

Family norm_family(Context& ctx, bool quick) {
  Family f;
  f.name = "norm";
  if (quick) {
    f.cases = {cbn_case(ctx, CbnPass::TrainForward, 4, 1024, 256)};
    f.candidates = {norm_candidate(8, 64, 8, 64), norm_candidate(4, 16, 8, 64), norm_candidate(8, 32, 8, 64)};
  } else {
    // The decoder's CBN in a training step of 8 images x 1024 rays and in inference (16384
    // rays at a time), and a layer1 batch norm of the encoder for 8 images.
    f.cases = {cbn_case(ctx, CbnPass::TrainForward, 8, 1024, 256), cbn_case(ctx, CbnPass::TrainBackward, 8, 1024, 256),
               cbn_case(ctx, CbnPass::EvalForward, 1, 16384, 256), batchnorm2d_case(ctx, false, 8, 64, 56),
               batchnorm2d_case(ctx, true, 8, 64, 56)};
    f.candidates = {norm_candidate(8, 64, 8, 64),  norm_candidate(4, 16, 8, 64),  norm_candidate(4, 64, 8, 64),
                    norm_candidate(16, 64, 8, 64), norm_candidate(8, 32, 8, 64),  norm_candidate(8, 128, 8, 64),
                    norm_candidate(8, 64, 4, 64),  norm_candidate(8, 64, 16, 64), norm_candidate(8, 64, 8, 128),
                    norm_candidate(8, 64, 8, 32)};
  }
  return f;
}

std::vector<Family> model_families(Context& ctx, bool quick) {
  return {gemm_family(ctx, quick), norm_family(ctx, quick)};
}

}  // namespace rayonet::tune
