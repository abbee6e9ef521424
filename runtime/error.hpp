// Errors raised by the runtime. Every OpenCL call goes through RAYONET_CL_CHECK,
// so a failure names the call and the error code by name.
#pragma once

#include <CL/cl.h>

#include <stdexcept>
#include <string>

namespace rayonet {

// Base of every error rayonet throws on purpose.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// An OpenCL call returned something other than CL_SUCCESS.
class ClError : public Error {
 public:
  ClError(cl_int code, const std::string& call, const std::string& detail = "");
  cl_int code() const { return code_; }

 private:
  cl_int code_;
};

// Device memory ran out (CL_MEM_OBJECT_ALLOCATION_FAILURE, CL_OUT_OF_RESOURCES on alloc,
// or a request above the device's limits).
class OutOfMemoryError : public Error {
 public:
  using Error::Error;
};

// A program failed to compile; what() carries the full build log.
class BuildError : public Error {
 public:
  BuildError(const std::string& program, const std::string& options, const std::string& log);
  const std::string& log() const { return log_; }

 private:
  std::string log_;
};

// The name of an OpenCL error code, e.g. "CL_OUT_OF_RESOURCES"; "CL_UNKNOWN_ERROR(-9999)"
// for codes outside the standard.
std::string cl_error_name(cl_int code);

// Throws ClError when code is not CL_SUCCESS.
void cl_check(cl_int code, const char* call);

}  // namespace rayonet

#define RAYONET_CL_CHECK(expr) ::rayonet::cl_check((expr), #expr)
