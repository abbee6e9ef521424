// Training loss and validation metric over ray batches. logits and targets are row-major
// [rays, samples] (all rays of all images stacked; samples = M depth samples per ray), targets
// hold 0/1 occupancies as floats. Results are deterministic: reruns are bitwise identical.
#pragma once

#include <cstdint>

#include "core/tensor.hpp"

namespace rayonet {

// loss[0] = sum over all elements of BCE-with-logits(x, y) / rays, i.e. summed over the
// samples of a ray and averaged over rays (and so over images). loss has one element.
void bce_with_logits_forward(Context& ctx, const Tensor& logits, const Tensor& targets, Tensor& loss);
// dlogits = upstream * (sigmoid(x) - y) / rays; dlogits may alias logits.
void bce_with_logits_backward(Context& ctx, const Tensor& logits, const Tensor& targets, float upstream,
                              Tensor& dlogits);

// Ray-space IoU counts over all samples: pred = sigmoid(logit) >= threshold, evaluated as
// logit >= float(logit(threshold)) (the threshold's logit is taken in double on the host);
// gt = target >= 0.5.
struct IouCounts {
  std::int64_t intersection = 0;
  std::int64_t union_count = 0;
  // intersection / union; 1 when the union is empty (nothing predicted, nothing there: the
  // prediction agrees perfectly). ONet's compute_iou divides 0 by 0 and gets NaN there;
  // callers that want another convention have the counts.
  double iou() const;
};
// Blocks until the counts are on the host. threshold must lie in (0, 1).
IouCounts ray_iou(Context& ctx, const Tensor& logits, const Tensor& targets, float threshold);

}  // namespace rayonet
