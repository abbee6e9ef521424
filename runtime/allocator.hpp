// Caching allocator for device memory. Freed blocks go to a free list and are handed out
// again for requests of a similar size, because clCreateBuffer is slow on some drivers and
// the training loop allocates the same shapes every step.
#pragma once

#include <CL/cl.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

namespace rayonet {

// One cl_mem owned by the allocator; destroying the last reference returns it to the cache.
struct DeviceBlock {
  cl_mem mem = nullptr;
  std::size_t bytes = 0;  // capacity of mem
};

struct AllocatorStats {
  std::size_t bytes_in_use = 0;     // capacity of blocks held by live buffers
  std::size_t peak_bytes_in_use = 0;
  std::size_t bytes_cached = 0;     // capacity of free blocks kept for reuse
  std::size_t device_allocations = 0;  // calls to clCreateBuffer
  std::size_t reuses = 0;              // requests served from the cache
};

class Allocator {
 public:
  // device_name: named in out-of-memory errors.
  Allocator(cl_context context, std::string device_name, std::uint64_t max_alloc_bytes, std::uint64_t global_mem_bytes);
  ~Allocator();
  Allocator(const Allocator&) = delete;
  Allocator& operator=(const Allocator&) = delete;

  // A block of at least `bytes` bytes; nullptr for bytes == 0. Throws OutOfMemoryError
  // (after emptying the cache and retrying) when the device cannot provide it.
  std::shared_ptr<DeviceBlock> allocate(std::size_t bytes);

  // Releases every cached free block back to the driver.
  void release_cached();

  AllocatorStats stats() const;
  void reset_peak();

  // Requests are rounded up to this granularity, so blocks of nearby sizes are shared.
  static std::size_t rounded_size(std::size_t bytes);

 private:
  struct State;
  std::shared_ptr<State> state_;  // shared with live blocks so they can return home
};

}  // namespace rayonet
