// One kernel argument as the host passes it: a buffer, a __local size or a scalar, with the
// OpenCL C type the kernel must declare for it and, where the caller gives one, its name.
// launch() (runtime/kernel_launch.hpp) sets a list of them; debug builds check each against
// the kernel's declaration first. Operand<T> is a buffer operand as kernels take it.
#pragma once

#include <CL/cl.h>

#include <cstdint>
#include <cstring>
#include <type_traits>

#include "runtime/buffer.hpp"
#include "runtime/context.hpp"

namespace rayonet {

// The OpenCL C name of a host scalar type, as CL_KERNEL_ARG_TYPE_NAME spells it.
template <class T>
constexpr const char* cl_type_name() {
  if constexpr (std::is_same_v<T, float>) return "float";
  else if constexpr (std::is_same_v<T, std::int32_t>) return "int";
  else if constexpr (std::is_same_v<T, std::uint32_t>) return "uint";
  else if constexpr (std::is_same_v<T, std::int64_t>) return "long";
  else if constexpr (std::is_same_v<T, std::uint64_t>) return "ulong";
  else static_assert(!std::is_same_v<T, T>, "no OpenCL C scalar type matches this host type");
}

// The OpenCL C name of a pointer to T, as CL_KERNEL_ARG_TYPE_NAME spells it.
template <class T>
constexpr const char* cl_pointer_type_name() {
  if constexpr (std::is_same_v<T, float>) return "float*";
  else if constexpr (std::is_same_v<T, std::int32_t>) return "int*";
  else if constexpr (std::is_same_v<T, std::uint32_t>) return "uint*";
  else if constexpr (std::is_same_v<T, std::int64_t>) return "long*";
  else if constexpr (std::is_same_v<T, std::uint64_t>) return "ulong*";
  else static_assert(!std::is_same_v<T, T>, "no OpenCL C pointer type matches this buffer's element type");
}

struct KernelArg {
  enum class Kind { Buffer, Local, Scalar };
  Kind kind = Kind::Scalar;
  // What the kernel must declare: "float*" for a Buffer<float>, "int" for an int; empty for
  // __local memory, whose element type the host does not know.
  const char* type = "";
  // The name the kernel declares it under (CL_KERNEL_ARG_NAME), checked in debug builds; null
  // where the caller names none.
  const char* name = nullptr;
  std::size_t size = 0;  // bytes clSetKernelArg takes: sizeof(cl_mem), the __local size, the scalar's
  cl_mem mem = nullptr;
  unsigned char value[8] = {};

  template <class T>
  static KernelArg buffer(const Buffer<T>& b) {
    KernelArg a;
    a.kind = Kind::Buffer;
    a.type = cl_pointer_type_name<T>();
    a.size = sizeof(cl_mem);
    a.mem = b.mem();
    return a;
  }
  static KernelArg local(const LocalMemory& l) {
    KernelArg a;
    a.kind = Kind::Local;
    a.size = l.bytes;
    return a;
  }
  template <class T, class = std::enable_if_t<std::is_arithmetic_v<T>>>
  static KernelArg scalar(T v) {
    static_assert(sizeof(T) <= sizeof(value), "scalar kernel arguments are at most 8 bytes");
    KernelArg a;
    a.type = cl_type_name<T>();
    a.size = sizeof(T);
    std::memcpy(a.value, &v, sizeof(T));
    return a;
  }

  // The pointer clSetKernelArg takes for this argument.
  const void* data() const {
    switch (kind) {
      case Kind::Buffer: return &mem;
      case Kind::Local: return nullptr;
      case Kind::Scalar: break;
    }
    return value;
  }
};

// A buffer operand as kernels take it: the buffer, then the element offset of the operand's
// first value in the buffer's whole memory block, two arguments (`x`, then `x_off`). An
// empty buffer is passed as a null cl_mem, for operands the kernel's options never read.
template <class T>
struct Operand {
  Buffer<T> buffer;
  std::int64_t offset = 0;
};

template <class T>
KernelArg kernel_arg(const Buffer<T>& b) {
  return KernelArg::buffer(b);
}
inline KernelArg kernel_arg(const LocalMemory& l) { return KernelArg::local(l); }
template <class T, class = std::enable_if_t<std::is_arithmetic_v<T>>>
KernelArg kernel_arg(T v) {
  return KernelArg::scalar(v);
}

}  // namespace rayonet
