// A launch's argument list, written in the kernel's order, for launch() (runtime/
// kernel_launch.hpp). The ops whose kernels take few arguments name each one as the kernel
// does, and debug builds check that name (CL_KERNEL_ARG_NAME) beside the type; the argument
// structs (e.g. gemm_args.hpp) build their list() with it unnamed, their fields being the
// names. Integers are narrowed to the kernels' int with a check (int_cast.hpp); an Operand is
// two arguments, its buffer (the named one) and its offset.
#pragma once

#include <cstdint>
#include <type_traits>
#include <utility>
#include <vector>

#include "core/ops/int_cast.hpp"
#include "core/tensor.hpp"
#include "runtime/kernel_arg.hpp"

namespace rayonet {

// A tensor as a kernel operand, `shift` values past its first.
inline Operand<float> operand(const Tensor& t, std::int64_t shift = 0) { return {t.buffer(), t.offset() + shift}; }
// An optional tensor: empty (a null cl_mem) where absent.
inline Operand<float> operand(const Tensor* t) { return t ? operand(*t) : Operand<float>{}; }
template <class T>
Operand<T> operand(const Buffer<T>& b) {
  return {b, static_cast<std::int64_t>(b.offset())};
}

class KernelArgs {
 public:
  // Room for the most arguments a kernel takes (gemm_tiled's 38), so building a list
  // allocates once.
  KernelArgs() { list_.reserve(40); }

  template <class I, std::enable_if_t<std::is_integral_v<I>, int> = 0>
  KernelArgs& arg(const char* name, I v) {
    return add(name, kernel_arg(to_int(static_cast<std::int64_t>(v))));
  }
  KernelArgs& arg(const char* name, float v) { return add(name, kernel_arg(v)); }
  template <class T>
  KernelArgs& arg(const char* name, const Operand<T>& o) {
    add(name, kernel_arg(o.buffer));
    return add(nullptr, kernel_arg(to_int(o.offset)));
  }
  KernelArgs& arg(const char* name, const Tensor& t) { return arg(name, operand(t)); }
  // A buffer the kernel takes without an offset.
  template <class T>
  KernelArgs& arg(const char* name, const Buffer<T>& b) {
    return add(name, kernel_arg(b));
  }

  // Unnamed, for the argument structs.
  template <class V>
  KernelArgs& arg(const V& v) {
    return arg(nullptr, v);
  }

  // Hands the list over, leaving this empty: a KernelArgs builds one launch's list.
  std::vector<KernelArg> list() { return std::move(list_); }

 private:
  KernelArgs& add(const char* name, KernelArg a) {
    a.name = name;
    list_.push_back(a);
    return *this;
  }

  std::vector<KernelArg> list_;
};

}  // namespace rayonet
