#include "core/model/network_programs.hpp"

#include <algorithm>
#include <string>

#include "core/ops/gemm.hpp"
#include "core/ops/norm_params.hpp"
#include "core/ops/reduce.hpp"

namespace rayonet {

namespace {

// A GEMM variant's product program and its gemm.cl program (the packing, split-K and mask
// kernels', and the product's when it writes a mask), one and the same where the profile runs
// products in gemm.cl. The epilogue is no part of a variant: one program serves them all.
void add_gemm(std::vector<ProgramRequest>& programs, const DeviceProfile& p, const GemmVariant& v) {
  for (const ProgramRequest& r : {gemm_product_program(p, v, false), gemm_tiled_program(p, v)}) {
    const bool listed = std::any_of(programs.begin(), programs.end(), [&](const ProgramRequest& q) {
      return q.source_name == r.source_name && q.options == r.options;
    });
    if (!listed) programs.push_back(r);
  }
}

ProgramRequest conv(int kernel, int stride) {
  const std::string k = std::to_string(kernel);
  return {"conv2d.cl", "-DKH=" + k + " -DKW=" + k + " -DSTRIDE=" + std::to_string(stride)};
}

// The ResNet-18 encoder's forward: conv1 7x7/2, 3x3/1 (im2col or Winograd) and 3x3/2 blocks, 1x1/2 downsamples,
// the 1x1 projections (the ImageNet normalisation, conv_local),
// batch norm, ReLU and adds, the stem's max pool, the global average pool; the plain GEMM
// variant (the fc layers, and nonzero_mask's program).
std::vector<ProgramRequest> encoder_forward(const DeviceProfile& p) {
  std::vector<ProgramRequest> programs = {{"conv2d_bias.cl", "-DBIAS_GRAD_LOCAL=64"},
                                          conv(7, 2),
                                          conv(1, 1),
                                          conv(3, 1),
                                          conv(3, 2),
                                          conv(1, 2),
                                          {"conv2d_winograd.cl", ""},
                                          {"conv2d_winograd4.cl", ""},
                                          {"batchnorm.cl", norm_options(p)},
                                          {"pointwise.cl", ""},
                                          {"pool.cl", "-DPOOL_K=3 -DPOOL_STRIDE=2 -DPOOL_PAD=1"}};
  add_gemm(programs, p, {});
  GemmVariant narrow;  // Winograd's products over 16 tiles or fewer (layer4 at batch 1)
  narrow.vecs = 1;
  add_gemm(programs, p, narrow);
  return programs;
}

}  // namespace

std::vector<ProgramRequest> inference_programs(const DeviceProfile& p) {
  std::vector<ProgramRequest> programs = encoder_forward(p);
  // Linear layers (their weight matrices are B transposed), the local map's projections
  // (pixels as rows: both operands transposed), and the decoder's inference path: fused
  // epilogues over masked (sparse) activations.
  GemmVariant tb, tt, masked;
  tb.trans_b = tt.trans_b = true;
  tt.trans_a = true;
  masked.a_mask = true;
  for (const GemmVariant& v : {tb, tt, masked}) add_gemm(programs, p, v);
  for (const char* file : {"concat.cl", "upsample.cl", "sample.cl"}) programs.push_back({file, ""});
  return programs;
}

std::vector<ProgramRequest> training_programs(const DeviceProfile& p) {
  std::vector<ProgramRequest> programs = encoder_forward(p);
  GemmVariant tb, tb_masked, ta, masked;
  tb.trans_b = tb_masked.trans_b = true;
  tb_masked.a_mask = masked.a_mask = true;
  ta.trans_a = true;
  for (const GemmVariant& v : {tb, tb_masked, ta, masked}) add_gemm(programs, p, v);
  for (const ProgramRequest& r : std::vector<ProgramRequest>{{"reduce.cl", reduce_options(p)},
                                                             {"cbn.cl", norm_options(p)},
                                                             {"loss.cl", "-DREDUCE_LOCAL=256"},
                                                             {"sparse_sample.cl", ""},
                                                             {"normalize.cl", ""},
                                                             {"concat.cl", ""},
                                                             {"adam.cl", ""}})
    programs.push_back(r);
  return programs;
}

}  // namespace rayonet
