#include "core/ops/loss.hpp"

#include <cmath>
#include <string>

#include "core/ops/kernel_args.hpp"
#include "runtime/kernel_launch.hpp"

namespace rayonet {

namespace {

constexpr std::size_t kLocal = 256;  // elementwise and per-row kernels
constexpr int kReduceLocal = 256;    // the single group of the final reductions

// Logits and targets: equal non-empty [rays, samples] matrices.
void check_pair(const char* op, const Tensor& logits, const Tensor& targets) {
  if (logits.rank() != 2 || logits.empty())
    throw Error(std::string(op) + ": logits must be a non-empty [rays, samples] matrix, got " +
                shape_string(logits.shape()));
  if (targets.shape() != logits.shape())
    throw Error(std::string(op) + ": targets " + shape_string(targets.shape()) + " do not match logits " +
                shape_string(logits.shape()));
}

std::string reduce_options() { return "-DREDUCE_LOCAL=" + std::to_string(kReduceLocal); }

}  // namespace

void bce_with_logits_forward(Context& ctx, const Tensor& logits, const Tensor& targets, Tensor& loss) {
  check_pair("bce_with_logits_forward", logits, targets);
  if (loss.numel() != 1)
    throw Error("bce_with_logits_forward: loss must have one element, got " + shape_string(loss.shape()));
  const int rows = static_cast<int>(logits.dim(0)), cols = static_cast<int>(logits.dim(1));
  Buffer<float> row_sums = ctx.alloc<float>(static_cast<std::size_t>(rows));
  launch(ctx, ctx.kernel("loss.cl", "bce_row_sums", reduce_options()), {static_cast<std::size_t>(rows)}, {kLocal},
         KernelArgs().arg("rows", rows).arg("cols", cols).arg("logits", logits).arg("targets", targets)
             .arg("row_sums", row_sums).list());
  launch(ctx, ctx.kernel("loss.cl", "sum_scaled", reduce_options()), {static_cast<std::size_t>(kReduceLocal)},
         {static_cast<std::size_t>(kReduceLocal)},
         KernelArgs()
             .arg("n", rows)
             .arg("x", row_sums)
             .arg("scale", static_cast<float>(1.0 / rows))
             .arg("out", loss)
             .list());
}

void bce_with_logits_backward(Context& ctx, const Tensor& logits, const Tensor& targets, float upstream,
                              Tensor& dlogits) {
  check_pair("bce_with_logits_backward", logits, targets);
  if (dlogits.shape() != logits.shape())
    throw Error("bce_with_logits_backward: dlogits " + shape_string(dlogits.shape()) + " does not match logits " +
                shape_string(logits.shape()));
  if (!std::isfinite(upstream)) throw Error("bce_with_logits_backward: upstream gradient is not finite");
  const float scale = static_cast<float>(static_cast<double>(upstream) / static_cast<double>(logits.dim(0)));
  launch(ctx, ctx.kernel("loss.cl", "bce_backward", reduce_options()), {static_cast<std::size_t>(logits.numel())},
         {kLocal},
         KernelArgs()
             .arg("n", logits.numel())
             .arg("scale", scale)
             .arg("logits", logits)
             .arg("targets", targets)
             .arg("dlogits", dlogits)
             .list());
}

double IouCounts::iou() const {
  return union_count == 0 ? 1.0 : static_cast<double>(intersection) / static_cast<double>(union_count);
}

IouCounts ray_iou(Context& ctx, const Tensor& logits, const Tensor& targets, float threshold) {
  check_pair("ray_iou", logits, targets);
  if (!(threshold > 0.0f && threshold < 1.0f))
    throw Error("ray_iou: threshold must lie in (0, 1), got " + std::to_string(threshold));
  const double t = threshold;
  const float logit_threshold = static_cast<float>(std::log(t / (1.0 - t)));
  const int rows = static_cast<int>(logits.dim(0)), cols = static_cast<int>(logits.dim(1));
  Buffer<int> counts = ctx.alloc<int>(2 * static_cast<std::size_t>(rows));
  Buffer<cl_long> totals = ctx.alloc<cl_long>(2);
  launch(ctx, ctx.kernel("loss.cl", "iou_row_counts", reduce_options()), {static_cast<std::size_t>(rows)}, {kLocal},
         KernelArgs().arg("rows", rows).arg("cols", cols).arg("threshold", logit_threshold).arg("logits", logits)
             .arg("targets", targets).arg("counts", counts).list());
  launch(ctx, ctx.kernel("loss.cl", "sum_counts", reduce_options()), {static_cast<std::size_t>(kReduceLocal)},
         {static_cast<std::size_t>(kReduceLocal)},
         KernelArgs().arg("rows", rows).arg("counts", counts).arg("totals", totals).list());
  const std::vector<cl_long> host = ctx.download(totals);
  return {host[0], host[1]};
}

}  // namespace rayonet
