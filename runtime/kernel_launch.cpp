#include "runtime/kernel_launch.hpp"

#include "runtime/cl_error.hpp"
#include "runtime/kernel_arg_check.hpp"

namespace rayonet {

void launch(Context& ctx, cl_kernel kernel, std::initializer_list<std::size_t> global,
            std::initializer_list<std::size_t> local, const std::vector<KernelArg>& args) {
#ifndef NDEBUG
  check_kernel_args(kernel, args.data(), args.size());
#endif
  for (std::size_t i = 0; i < args.size(); ++i)
    RAYONET_CL_CHECK(clSetKernelArg(kernel, static_cast<cl_uint>(i), args[i].size, args[i].data()));
  ctx.launch(kernel, global, local);  // the arguments are set: Context::launch adds none
}

}  // namespace rayonet
