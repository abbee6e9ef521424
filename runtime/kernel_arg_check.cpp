#include "runtime/kernel_arg_check.hpp"

#include <string>

#include "runtime/cl_error.hpp"

namespace rayonet {

namespace {

std::string kernel_name(cl_kernel kernel) {
  char name[128] = {0};
  clGetKernelInfo(kernel, CL_KERNEL_FUNCTION_NAME, sizeof name - 1, name, nullptr);
  return name;
}

std::string arg_text(cl_kernel kernel, cl_uint index, cl_kernel_arg_info what) {
  std::size_t size = 0;
  RAYONET_CL_CHECK(clGetKernelArgInfo(kernel, index, what, 0, nullptr, &size));
  std::string text(size, '\0');
  RAYONET_CL_CHECK(clGetKernelArgInfo(kernel, index, what, size, text.data(), nullptr));
  while (!text.empty() && text.back() == '\0') text.pop_back();
  return text;
}

const char* address_space(cl_kernel_arg_address_qualifier q) {
  switch (q) {
    case CL_KERNEL_ARG_ADDRESS_GLOBAL: return "__global ";
    case CL_KERNEL_ARG_ADDRESS_CONSTANT: return "__constant ";
    case CL_KERNEL_ARG_ADDRESS_LOCAL: return "__local ";
    default: return "";
  }
}

// What the host passes, in the kernel's terms.
std::string host_text(const KernelArg& a) {
  switch (a.kind) {
    case KernelArg::Kind::Buffer: return std::string("a buffer of ") + a.type;
    case KernelArg::Kind::Local: return "__local memory of " + std::to_string(a.size) + " bytes";
    case KernelArg::Kind::Scalar: break;
  }
  return std::string("a value of type ") + a.type;
}

bool matches(const KernelArg& a, cl_kernel_arg_address_qualifier q, const std::string& type) {
  switch (a.kind) {
    case KernelArg::Kind::Buffer:
      return (q == CL_KERNEL_ARG_ADDRESS_GLOBAL || q == CL_KERNEL_ARG_ADDRESS_CONSTANT) && type == a.type;
    case KernelArg::Kind::Local: return q == CL_KERNEL_ARG_ADDRESS_LOCAL;
    case KernelArg::Kind::Scalar: break;
  }
  return q == CL_KERNEL_ARG_ADDRESS_PRIVATE && type == a.type;
}

}  // namespace

void check_kernel_args(cl_kernel kernel, const KernelArg* args, std::size_t count) {
  cl_uint declared = 0;
  RAYONET_CL_CHECK(clGetKernelInfo(kernel, CL_KERNEL_NUM_ARGS, sizeof declared, &declared, nullptr));
  if (declared != count)
    throw Error("kernel " + kernel_name(kernel) + " takes " + std::to_string(declared) + " arguments, the launch passes " +
                std::to_string(count));
  for (cl_uint i = 0; i < declared; ++i) {
    cl_kernel_arg_address_qualifier q = 0;
    const cl_int err = clGetKernelArgInfo(kernel, i, CL_KERNEL_ARG_ADDRESS_QUALIFIER, sizeof q, &q, nullptr);
    if (err == CL_KERNEL_ARG_INFO_NOT_AVAILABLE)
      throw Error("kernel " + kernel_name(kernel) +
                  ": the driver keeps no argument information (the program was not built with -cl-kernel-arg-info)");
    RAYONET_CL_CHECK(err);
    const std::string type = arg_text(kernel, i, CL_KERNEL_ARG_TYPE_NAME);
    const std::string name = arg_text(kernel, i, CL_KERNEL_ARG_NAME);
    if (args[i].name && name != args[i].name)
      throw Error("kernel " + kernel_name(kernel) + ": argument " + std::to_string(i) + " is " + name +
                  ", the launch passes " + args[i].name + " there");
    if (!matches(args[i], q, type))
      throw Error("kernel " + kernel_name(kernel) + ": argument " + std::to_string(i) + " (" + name +
                  ") is declared " + address_space(q) + type + ", the launch passes " + host_text(args[i]));
  }
}

}  // namespace rayonet
