// The errors rayonet throws, without OpenCL: host-only code (file readers, geometry) includes
// this; the OpenCL call errors are in runtime/cl_error.hpp.
#pragma once

#include <stdexcept>
#include <string>

namespace rayonet {

// Base of every error rayonet throws on purpose.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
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

}  // namespace rayonet

