#include "core/model/network_programs.hpp"

#include <string>

namespace rayonet {

namespace {

// The options core/ops/gemm.cpp compiles gemm.cl with: which operands are transposed,
// which epilogue parts and masks are on; 8-row tiles of two float16 vectors (N > 16).
struct GemmVariant {
  bool a_mask = false, out_mask = false, trans_a = false, trans_b = false, bias = false, relu = false,
       sigmoid = false, scale = false, out2 = false;
};

ProgramRequest gemm(const GemmVariant& v) {
  const auto flag = [](const char* name, bool on) { return std::string(" -D") + name + "=" + (on ? "1" : "0"); };
  std::string options = flag("A_MASK", v.a_mask) + flag("OUT_MASK", v.out_mask) + flag("TRANS_A", v.trans_a) +
                        flag("TRANS_B", v.trans_b) + flag("HAS_BIAS", v.bias) + flag("RELU", v.relu) +
                        flag("SIGMOID", v.sigmoid) + flag("HAS_SCALE", v.scale) + flag("OUT2", v.out2) +
                        " -DTM=8 -DTNV=2";
  return {"gemm.cl", options.substr(1)};
}

ProgramRequest conv(int kernel, int stride) {
  const std::string k = std::to_string(kernel);
  return {"conv2d.cl", "-DKH=" + k + " -DKW=" + k + " -DSTRIDE=" + std::to_string(stride)};
}

// The ResNet-18 encoder's forward: conv1 7x7/2, 3x3/1 and 3x3/2 blocks, 1x1/2 downsamples,
// the 1x1 projections (the ImageNet normalisation, conv_local),
// batch norm, ReLU and adds, the stem's max pool, the global average pool.
std::vector<ProgramRequest> encoder_forward() {
  return {{"conv2d_bias.cl", "-DBIAS_GRAD_LOCAL=64"},
          gemm({}),
          conv(7, 2),
          conv(1, 1),
          conv(3, 1),
          conv(3, 2),
          conv(1, 2),
          {"batchnorm.cl", "-DVEC=8 -DROWS_PER_ITEM=64"},
          {"pointwise.cl", ""},
          {"pool.cl", "-DPOOL_K=3 -DPOOL_STRIDE=2 -DPOOL_PAD=1"},
          {"pool.cl", ""}};
}

}  // namespace

std::vector<ProgramRequest> inference_programs() {
  std::vector<ProgramRequest> programs = encoder_forward();
  GemmVariant tb, tb_bias;
  tb.trans_b = tb_bias.trans_b = tb_bias.bias = true;
  // The decoder's inference path: fused epilogues over masked (sparse) activations.
  GemmVariant relu, out2, scaled, sigmoid;
  for (GemmVariant* v : {&relu, &out2, &scaled, &sigmoid}) v->a_mask = v->out_mask = v->bias = true;
  relu.relu = scaled.relu = scaled.scale = true;
  out2.out2 = true;
  sigmoid.out_mask = false;
  sigmoid.sigmoid = true;
  for (const GemmVariant& v : {tb, tb_bias, relu, out2, scaled, sigmoid}) programs.push_back(gemm(v));
  for (const char* file : {"gemm.cl", "concat.cl", "upsample.cl", "sample.cl"}) programs.push_back({file, ""});
  return programs;
}

std::vector<ProgramRequest> training_programs() {
  std::vector<ProgramRequest> programs = encoder_forward();
  GemmVariant tb, tb_bias, tb_relu_mask, tb_masked, tb_masked_relu, ta, masked;
  for (GemmVariant* v : {&tb, &tb_bias, &tb_relu_mask, &tb_masked, &tb_masked_relu}) v->trans_b = true;
  for (GemmVariant* v : {&tb_bias, &tb_relu_mask, &tb_masked, &tb_masked_relu}) v->bias = true;
  tb_relu_mask.out_mask = tb_relu_mask.relu = true;
  tb_masked.a_mask = true;
  tb_masked_relu.a_mask = tb_masked_relu.out_mask = tb_masked_relu.relu = true;
  ta.trans_a = true;
  masked.a_mask = true;
  for (const GemmVariant& v : {tb, tb_bias, tb_relu_mask, tb_masked, tb_masked_relu, ta, masked})
    programs.push_back(gemm(v));
  for (const ProgramRequest& r : std::vector<ProgramRequest>{{"reduce.cl", "-DLANES=64 -DVEC=8"},
                                                             {"cbn.cl", "-DVEC=8 -DROWS_PER_ITEM=64"},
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
