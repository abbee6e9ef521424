// The debug builds' check of a launch's arguments against the kernel's declaration: the
// number of arguments, and each one's address space, OpenCL C type and, where the launch
// names it, name (CL_KERNEL_ARG_*, which programs carry when built with -cl-kernel-arg-info,
// as debug builds build them), so that swapped arguments fail at the launch instead of
// computing garbage.
#pragma once

#include <CL/cl.h>

#include <cstddef>

#include "runtime/kernel_arg.hpp"

namespace rayonet {

// Throws Error naming the kernel, the argument (index and name) and both types or names at
// the first argument the kernel declares differently, or when the counts differ.
void check_kernel_args(cl_kernel kernel, const KernelArg* args, std::size_t count);

}  // namespace rayonet
