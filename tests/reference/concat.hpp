// Host reference for core/ops/concat: tensors as [rows, width] blocks (a matrix's columns, or
// an NCHW image's C * H * W values), concatenated along the width; the backward splits.
#pragma once

#include <cstddef>
#include <vector>

namespace rayonet::reference {

inline std::vector<double> concat_forward(const std::vector<std::vector<double>>& parts,
                                          const std::vector<std::size_t>& widths, std::size_t rows) {
  std::vector<double> out;
  for (std::size_t r = 0; r < rows; ++r)
    for (std::size_t i = 0; i < parts.size(); ++i)
      out.insert(out.end(), parts[i].begin() + static_cast<std::ptrdiff_t>(r * widths[i]),
                 parts[i].begin() + static_cast<std::ptrdiff_t>((r + 1) * widths[i]));
  return out;
}

inline std::vector<std::vector<double>> concat_backward(const std::vector<double>& dout,
                                                        const std::vector<std::size_t>& widths, std::size_t rows) {
  std::vector<std::vector<double>> dparts(widths.size());
  std::size_t k = 0;
  for (std::size_t r = 0; r < rows; ++r)
    for (std::size_t i = 0; i < widths.size(); ++i)
      for (std::size_t c = 0; c < widths[i]; ++c) dparts[i].push_back(dout[k++]);
  return dparts;
}

}  // namespace rayonet::reference
