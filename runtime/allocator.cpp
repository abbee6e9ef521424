#include "runtime/allocator.hpp"

#include <map>
#include <mutex>
#include <sstream>
#include <utility>

#include "runtime/cl_error.hpp"

namespace rayonet {

struct Allocator::State {
  cl_context context = nullptr;
  std::string device_name;
  std::uint64_t max_alloc_bytes = 0;
  std::uint64_t global_mem_bytes = 0;
  mutable std::mutex mutex;
  std::multimap<std::size_t, cl_mem> free_blocks;  // capacity -> block
  AllocatorStats stats;

  ~State() {
    for (auto& [bytes, mem] : free_blocks) clReleaseMemObject(mem);
    clReleaseContext(context);
  }

  void release_free_locked() {
    for (auto& [bytes, mem] : free_blocks) clReleaseMemObject(mem);
    free_blocks.clear();
    stats.bytes_cached = 0;
  }

  void give_back(DeviceBlock* block) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      stats.bytes_in_use -= block->bytes;
      stats.bytes_cached += block->bytes;
      free_blocks.emplace(block->bytes, block->mem);
    }
    delete block;
  }
};

static std::string mib(std::uint64_t bytes) {
  std::ostringstream s;
  s.precision(1);
  s << std::fixed << bytes / (1024.0 * 1024.0) << " MiB";
  return s.str();
}

Allocator::Allocator(cl_context context, std::string device_name, std::uint64_t max_alloc_bytes,
                     std::uint64_t global_mem_bytes)
    : state_(std::make_shared<State>()) {
  RAYONET_CL_CHECK(clRetainContext(context));
  state_->context = context;
  state_->device_name = std::move(device_name);
  state_->max_alloc_bytes = max_alloc_bytes;
  state_->global_mem_bytes = global_mem_bytes;
}

Allocator::~Allocator() = default;

std::size_t Allocator::rounded_size(std::size_t bytes) {
  // 256-byte granularity below 1 MiB, then steps of 1/8 of the next power of two: waste stays below 25%.
  if (bytes <= (1u << 20)) return (bytes + 255) / 256 * 256;
  std::size_t pow2 = 1u << 20;
  while (pow2 < bytes) pow2 <<= 1;
  const std::size_t step = pow2 / 8;
  return (bytes + step - 1) / step * step;
}

std::shared_ptr<DeviceBlock> Allocator::allocate(std::size_t bytes) {
  if (bytes == 0) return nullptr;
  const std::size_t size = rounded_size(bytes);
  std::shared_ptr<State> state = state_;
  std::unique_lock<std::mutex> lock(state->mutex);

  if (size > state->max_alloc_bytes)
    throw OutOfMemoryError("device buffer of " + mib(size) + " exceeds the largest allocation of " +
                           state->device_name + " (" + mib(state->max_alloc_bytes) + ")");

  cl_mem mem = nullptr;
  auto it = state->free_blocks.find(size);
  if (it != state->free_blocks.end()) {
    mem = it->second;
    state->free_blocks.erase(it);
    state->stats.bytes_cached -= size;
    state->stats.reuses++;
  } else {
    cl_int err = CL_SUCCESS;
    for (int attempt = 0; attempt < 2; ++attempt) {
      mem = clCreateBuffer(state->context, CL_MEM_READ_WRITE, size, nullptr, &err);
      if (err == CL_SUCCESS) break;
      if (attempt == 0 && (err == CL_MEM_OBJECT_ALLOCATION_FAILURE || err == CL_OUT_OF_RESOURCES ||
                           err == CL_OUT_OF_HOST_MEMORY))
        state->release_free_locked();  // give cached memory back and try once more
      else
        break;
    }
    if (err != CL_SUCCESS) {
      if (err == CL_MEM_OBJECT_ALLOCATION_FAILURE || err == CL_OUT_OF_RESOURCES || err == CL_OUT_OF_HOST_MEMORY)
        throw OutOfMemoryError("out of device memory on " + state->device_name + ": requested " + mib(size) + " with " +
                               mib(state->stats.bytes_in_use) + " in use of " + mib(state->global_mem_bytes) +
                               " (" + cl_error_name(err) + ")");
      throw ClError(err, "clCreateBuffer", std::to_string(size) + " bytes");
    }
    state->stats.device_allocations++;
  }
  state->stats.bytes_in_use += size;
  if (state->stats.bytes_in_use > state->stats.peak_bytes_in_use)
    state->stats.peak_bytes_in_use = state->stats.bytes_in_use;
  lock.unlock();

  return std::shared_ptr<DeviceBlock>(new DeviceBlock{mem, size},
                                      [state](DeviceBlock* b) { state->give_back(b); });
}

void Allocator::release_cached() {
  std::lock_guard<std::mutex> lock(state_->mutex);
  state_->release_free_locked();
}

AllocatorStats Allocator::stats() const {
  std::lock_guard<std::mutex> lock(state_->mutex);
  return state_->stats;
}

void Allocator::reset_peak() {
  std::lock_guard<std::mutex> lock(state_->mutex);
  state_->stats.peak_bytes_in_use = state_->stats.bytes_in_use;
}

}  // namespace rayonet
