// Launches whose arguments come as a list of KernelArgs, which an op's argument struct writes
// in its kernel's order (e.g. core/ops/gemm_args.hpp). Debug builds build programs with
// -cl-kernel-arg-info and check the list against the kernel's declaration before setting it
// (runtime/kernel_arg_check.hpp); release builds only set it.
#pragma once

#include <CL/cl.h>

#include <cstddef>
#include <initializer_list>
#include <vector>

#include "runtime/context.hpp"
#include "runtime/kernel_arg.hpp"

namespace rayonet {

// Context::launch with the arguments of `args`: sets them in order and enqueues kernel over
// `global` work-items in groups of `local`.
void launch(Context& ctx, cl_kernel kernel, std::initializer_list<std::size_t> global,
            std::initializer_list<std::size_t> local, const std::vector<KernelArg>& args);

}  // namespace rayonet
