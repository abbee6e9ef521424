// Adam over flat parameter buffers, matching torch.optim.Adam with its defaults (no weight
// decay, no amsgrad). params, grads and the moment buffers m, v share one shape; m and v
// start at zero (fill them once) and belong to the parameters for the whole run.
#pragma once

#include <cstdint>

#include "core/tensor.hpp"

namespace rayonet {

// Doubles, like torch's Python floats: 1 - beta is formed in double before it is rounded to
// fp32 (1 - 0.999f would be 1.3e-5 away from 0.001 in relative terms).
struct AdamConfig {
  double lr = 1e-3;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;
};

// One update with step number `step` (1 for the first call, then 2, 3, ...); the bias
// corrections 1 - beta^step are computed on the host in double.
void adam_step(Context& ctx, Tensor& params, const Tensor& grads, Tensor& m, Tensor& v, std::int64_t step,
               const AdamConfig& config = {});

// grads = 0, before the backward pass of the next step accumulates into them.
void zero_grad(Context& ctx, Tensor& grads);

}  // namespace rayonet
