#include "core/ops/sample.hpp"

#include <string>

#include "core/ops/kernel_args.hpp"
#include "runtime/kernel_launch.hpp"

namespace rayonet {

namespace {

struct SampleSizes {
  std::int64_t b, ch, h, w, t;
};

SampleSizes check_forward(const char* op, const Tensor& features, const Tensor& coords, const Tensor& x0,
                          const Tensor& relu_x0) {
  if (features.rank() != 4 || features.empty())
    throw Error(std::string(op) + ": features must be a non-empty [B, H, W, Ch] map, got " +
                shape_string(features.shape()));
  const std::int64_t b = features.dim(0), h = features.dim(1), w = features.dim(2), ch = features.dim(3);
  if (coords.rank() != 3 || coords.dim(0) != b || coords.dim(2) != 2 || coords.empty())
    throw Error(std::string(op) + ": coords must be [B=" + std::to_string(b) + ", T > 0, 2], got " +
                shape_string(coords.shape()));
  const std::int64_t t = coords.dim(1);
  for (const Tensor* out : {&x0, &relu_x0})
    if (out->shape() != Shape{b * t, ch + 2})
      throw Error(std::string(op) + ": x0 and relu_x0 must be [B * T, 2 + Ch] = " + shape_string({b * t, ch + 2}) +
                  ", got " + shape_string(out->shape()));
  return {b, ch, h, w, t};
}

}  // namespace

void sample_decoder_input(Context& ctx, const Tensor& features, const Tensor& coords, Tensor& x0, Tensor& relu_x0,
                          float eps) {
  const SampleSizes s = check_forward("sample_decoder_input", features, coords, x0, relu_x0);
  launch(ctx, ctx.kernel("sample.cl", "mixer_input_rays"), {static_cast<std::size_t>(s.b * s.t)},
         {static_cast<std::size_t>(ctx.profile().sample_rays_local)},
         KernelArgs()
             .arg("channels", s.ch)
             .arg("height", s.h)
             .arg("width", s.w)
             .arg("rays", s.t)
             .arg("total_rays", s.b * s.t)
             .arg("eps", eps)
             .arg("features", features)
             .arg("coords", coords)
             .arg("x0", x0)
             .arg("a0", relu_x0)
             .list());
}

}  // namespace rayonet
