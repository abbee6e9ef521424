// A typed view of device memory: a block from the caching allocator, an element offset and
// an element count. Views share the block, so slicing is free and the memory returns to the
// allocator when the last view goes. Kernels receive mem() and offset() separately because
// OpenCL sub-buffers need offsets aligned to CL_DEVICE_MEM_BASE_ADDR_ALIGN.
#pragma once

#include <cstddef>
#include <memory>
#include <string>

#include "runtime/allocator.hpp"
#include "runtime/error.hpp"

namespace rayonet {

template <class T>
class Buffer {
 public:
  Buffer() = default;
  Buffer(std::shared_ptr<DeviceBlock> block, std::size_t offset, std::size_t size)
      : block_(std::move(block)), offset_(offset), size_(size) {}

  cl_mem mem() const { return block_ ? block_->mem : nullptr; }
  std::size_t offset() const { return offset_; }  // in elements
  std::size_t size() const { return size_; }      // in elements
  std::size_t bytes() const { return size_ * sizeof(T); }
  bool empty() const { return size_ == 0; }

  // Elements [offset, offset + count) of this view.
  Buffer slice(std::size_t offset, std::size_t count) const {
    if (offset > size_ || count > size_ - offset)
      throw Error("Buffer::slice: range [" + std::to_string(offset) + ", " + std::to_string(offset + count) +
                  ") is outside a buffer of " + std::to_string(size_) + " elements");
    return Buffer(block_, offset_ + offset, count);
  }

 private:
  std::shared_ptr<DeviceBlock> block_;
  std::size_t offset_ = 0;
  std::size_t size_ = 0;
};

}  // namespace rayonet
