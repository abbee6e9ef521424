// A float32 tensor on a device: a shape and a view of device memory, dense and row-major
// (the last dimension is contiguous). Tensors are cheap handles: copying one shares the data.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <string>
#include <vector>

#include "core/shape.hpp"
#include "runtime/buffer.hpp"
#include "runtime/context.hpp"

namespace rayonet {

class Tensor {
 public:
  Tensor() = default;
  Tensor(Shape shape, Buffer<float> buffer);

  // Uninitialised device memory of the given shape.
  static Tensor empty(Context& ctx, Shape shape);
  static Tensor zeros(Context& ctx, Shape shape);
  // Copies host data (row-major, shape_numel(shape) values) to the device.
  static Tensor from_host(Context& ctx, Shape shape, const std::vector<float>& values);

  std::vector<float> to_host(Context& ctx) const;

  const Shape& shape() const { return shape_; }
  int rank() const { return static_cast<int>(shape_.size()); }
  // Size of dimension d; negative d counts from the end.
  std::int64_t dim(int d) const;
  std::int64_t numel() const { return static_cast<std::int64_t>(buffer_.size()); }
  bool empty() const { return buffer_.empty(); }

  const Buffer<float>& buffer() const { return buffer_; }
  cl_mem mem() const { return buffer_.mem(); }
  int offset() const { return static_cast<int>(buffer_.offset()); }  // in floats, for kernel arguments

  // The same data with another shape of equal element count.
  Tensor view(Shape shape) const;
  // Rows [begin, begin + count) along dimension 0.
  Tensor slice_rows(std::int64_t begin, std::int64_t count) const;

 private:
  Shape shape_;
  Buffer<float> buffer_;
};

}  // namespace rayonet
