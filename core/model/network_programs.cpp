#include "core/model/network_programs.hpp"

#include <algorithm>
#include <string>

#include "core/ops/gemm.hpp"
#include "core/ops/norm_params.hpp"
#include "core/ops/reduce.hpp"

namespace rayonet {

namespace {

// A GEMM variant's product program and its gemm.cl program (the packing and split-K kernels'),
// one and the same where the profile runs products in gemm.cl.
void add_gemm(std::vector<ProgramRequest>& programs, const DeviceProfile& p, const GemmVariant& v) {
  for (const ProgramRequest& r : {gemm_product_program(p, v), gemm_tiled_program(v)}) {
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

// The ResNet-18 encoder's forward: conv1 7x7/2, 3x3/1 and 3x3/2 blocks, 1x1/2 downsamples,
// the 1x1 projections (the ImageNet normalisation, conv_local),
// batch norm, ReLU and adds, the stem's max pool, the global average pool.
std::vector<ProgramRequest> encoder_forward(const DeviceProfile& p) {
  std::vector<ProgramRequest> programs = {{"conv2d_bias.cl", "-DBIAS_GRAD_LOCAL=64"},
                                          conv(7, 2),
                                          conv(1, 1),
                                          conv(3, 1),
                                          conv(3, 2),
                                          conv(1, 2),
                                          {"batchnorm.cl", norm_options(p)},
                                          {"pointwise.cl", ""},
                                          {"pool.cl", "-DPOOL_K=3 -DPOOL_STRIDE=2 -DPOOL_PAD=1"},
                                          {"pool.cl", ""}};
  add_gemm(programs, p, {});
  return programs;
}

}  // namespace

std::vector<ProgramRequest> inference_programs(const DeviceProfile& p) {
  std::vector<ProgramRequest> programs = encoder_forward(p);
  GemmVariant tb, tb_bias;
  tb.trans_b = tb_bias.trans_b = tb_bias.bias = true;
  // The decoder's inference path: fused epilogues over masked (sparse) activations.
  GemmVariant relu, out2, scaled, sigmoid;
  for (GemmVariant* v : {&relu, &out2, &scaled, &sigmoid}) v->a_mask = v->out_mask = v->bias = true;
  relu.relu = scaled.relu = scaled.scale = true;
  out2.out2 = true;
  sigmoid.out_mask = false;
  sigmoid.sigmoid = true;
  for (const GemmVariant& v : {tb, tb_bias, relu, out2, scaled, sigmoid}) add_gemm(programs, p, v);
  for (const char* file : {"gemm.cl", "concat.cl", "upsample.cl", "sample.cl"}) programs.push_back({file, ""});
  return programs;
}

std::vector<ProgramRequest> training_programs(const DeviceProfile& p) {
  std::vector<ProgramRequest> programs = encoder_forward(p);
  GemmVariant tb, tb_bias, tb_relu_mask, tb_masked, tb_masked_relu, ta, masked;
  for (GemmVariant* v : {&tb, &tb_bias, &tb_relu_mask, &tb_masked, &tb_masked_relu}) v->trans_b = true;
  for (GemmVariant* v : {&tb_bias, &tb_relu_mask, &tb_masked, &tb_masked_relu}) v->bias = true;
  tb_relu_mask.out_mask = tb_relu_mask.relu = true;
  tb_masked.a_mask = true;
  tb_masked_relu.a_mask = tb_masked_relu.out_mask = tb_masked_relu.relu = true;
  ta.trans_a = true;
  masked.a_mask = true;
  for (const GemmVariant& v : {tb, tb_bias, tb_relu_mask, tb_masked, tb_masked_relu, ta, masked})
    add_gemm(programs, p, v);
  for (const ProgramRequest& r : std::vector<ProgramRequest>{{"reduce.cl", reduce_options(p)},
                                                             {"cbn.cl", norm_options(p)},
                                                             {"loss.cl", "-DREDUCE_LOCAL=256"},
                                                             {"gemm.cl", ""},
                                                             {"sparse_sample.cl", ""},
                                                             {"normalize.cl", ""},
                                                             {"concat.cl", ""},
                                                             {"adam.cl", ""}})
    programs.push_back(r);
  return programs;
}

}  // namespace rayonet
