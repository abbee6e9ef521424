// Errors of OpenCL calls. Every OpenCL call goes through RAYONET_CL_CHECK, so a failure
// names the call and the error code by name.
#pragma once

#include <CL/cl.h>

#include <string>

#include "runtime/error.hpp"

namespace rayonet {

// An OpenCL call returned something other than CL_SUCCESS.
class ClError : public Error {
 public:
  ClError(cl_int code, const std::string& call, const std::string& detail = "");
  cl_int code() const { return code_; }

 private:
  cl_int code_;
};

// The name of an OpenCL error code, e.g. "CL_OUT_OF_RESOURCES"; "CL_UNKNOWN_ERROR(-9999)"
// for codes outside the standard.
std::string cl_error_name(cl_int code);

// Throws ClError when code is not CL_SUCCESS.
void cl_check(cl_int code, const char* call);

}  // namespace rayonet

#define RAYONET_CL_CHECK(expr) ::rayonet::cl_check((expr), #expr)
