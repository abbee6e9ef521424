#include "core/tensor.hpp"

#include <limits>

namespace rayonet {

Tensor::Tensor(Shape shape, Buffer<float> buffer) : shape_(std::move(shape)), buffer_(std::move(buffer)) {
  if (shape_numel(shape_) != static_cast<std::int64_t>(buffer_.size()))
    throw Error("tensor shape " + shape_string(shape_) + " does not match a buffer of " +
                std::to_string(buffer_.size()) + " floats");
  // Kernels index with 32-bit ints.
  if (buffer_.offset() + buffer_.size() > static_cast<std::size_t>(std::numeric_limits<int>::max()))
    throw Error("tensor " + shape_string(shape_) + " is too large for 32-bit kernel indexing");
}

Tensor Tensor::empty(Context& ctx, Shape shape) {
  const std::int64_t n = shape_numel(shape);
  return Tensor(std::move(shape), ctx.alloc<float>(static_cast<std::size_t>(n)));
}

Tensor Tensor::zeros(Context& ctx, Shape shape) {
  Tensor t = empty(ctx, std::move(shape));
  ctx.fill(t.buffer_, 0.0f);
  return t;
}

Tensor Tensor::from_host(Context& ctx, Shape shape, const std::vector<float>& values) {
  if (shape_numel(shape) != static_cast<std::int64_t>(values.size()))
    throw Error("from_host: shape " + shape_string(shape) + " needs " + std::to_string(shape_numel(shape)) +
                " values, got " + std::to_string(values.size()));
  Tensor t = empty(ctx, std::move(shape));
  ctx.write(t.buffer_, values.data());
  return t;
}

std::vector<float> Tensor::to_host(Context& ctx) const { return ctx.download(buffer_); }

std::int64_t Tensor::dim(int d) const {
  const int r = rank();
  const int i = d < 0 ? d + r : d;
  if (i < 0 || i >= r) throw Error("dimension " + std::to_string(d) + " out of range for shape " + shape_string(shape_));
  return shape_[static_cast<std::size_t>(i)];
}

Tensor Tensor::view(Shape shape) const {
  if (shape_numel(shape) != numel())
    throw Error("cannot view " + shape_string(shape_) + " as " + shape_string(shape));
  return Tensor(std::move(shape), buffer_);
}

Tensor Tensor::slice_rows(std::int64_t begin, std::int64_t count) const {
  if (rank() == 0) throw Error("slice_rows on a scalar tensor");
  if (begin < 0 || count < 0 || begin + count > shape_[0])
    throw Error("slice_rows [" + std::to_string(begin) + ", " + std::to_string(begin + count) + ") outside " +
                shape_string(shape_));
  const std::int64_t row = shape_[0] == 0 ? 0 : numel() / shape_[0];
  Shape s = shape_;
  s[0] = count;
  return Tensor(std::move(s), buffer_.slice(static_cast<std::size_t>(begin * row), static_cast<std::size_t>(count * row)));
}

}  // namespace rayonet
