// Declarations of the table that cmake/EmbedKernels.cmake generates from kernels/*.cl.
#pragma once

#include <cstddef>

namespace rayonet::embedded {

struct KernelFile {
  const char* name;
  const char* data;
  std::size_t size;
};

extern const KernelFile kernel_files[];
extern const std::size_t kernel_file_count;

}  // namespace rayonet::embedded
