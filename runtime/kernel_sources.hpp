// The OpenCL sources of kernels/*.cl, embedded into the library at build time so an installed
// binary needs no source tree. Setting RAYONET_KERNEL_DIR to a folder makes rayonet read the
// .cl files from there instead (for editing kernels without rebuilding).
#pragma once

#include <string>
#include <vector>

namespace rayonet {

// The source of kernels/<name> (e.g. "gemm.cl") with its `#include "x.cl"` lines replaced by
// those files. Throws Error naming the file when it does not exist.
std::string kernel_source(const std::string& name);

// Names of all embedded kernel files.
std::vector<std::string> kernel_source_names();

}  // namespace rayonet
