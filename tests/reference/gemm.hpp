// Host reference for gemm_strided_batched in double precision, on whole host copies of the
// buffers: returns C's buffer after the call, so elements outside the views must stay as
// they were.
#pragma once

#include <cstdint>
#include <vector>

#include "core/ops/gemm.hpp"

namespace rayonet::reference {

struct HostMatrix {
  const std::vector<float>* data = nullptr;
  std::int64_t offset = 0, ld = 0, stride = 0;  // in floats
};

inline std::vector<double> gemm_strided_batched(const GemmShape& s, const HostMatrix& a, const HostMatrix& b,
                                                const std::vector<float>& c, const HostMatrix& c_view,
                                                std::int64_t batch, const std::vector<float>* bias, bool relu) {
  const bool ta = s.trans_a == Transpose::Yes, tb = s.trans_b == Transpose::Yes;
  std::vector<double> out(c.begin(), c.end());
  for (std::int64_t p = 0; p < batch; ++p)
    for (std::int64_t m = 0; m < s.m; ++m)
      for (std::int64_t n = 0; n < s.n; ++n) {
        double acc = 0;
        for (std::int64_t k = 0; k < s.k; ++k) {
          const std::int64_t ia = a.offset + p * a.stride + (ta ? k * a.ld + m : m * a.ld + k);
          const std::int64_t ib = b.offset + p * b.stride + (tb ? n * b.ld + k : k * b.ld + n);
          acc += static_cast<double>((*a.data)[static_cast<std::size_t>(ia)]) * (*b.data)[static_cast<std::size_t>(ib)];
        }
        const auto ic = static_cast<std::size_t>(c_view.offset + p * c_view.stride + m * c_view.ld + n);
        double v = s.alpha * acc;
        if (s.beta != 0.0f) v += static_cast<double>(s.beta) * c[ic];
        if (bias) v += (*bias)[static_cast<std::size_t>(n)];
        if (relu && v < 0) v = 0;
        out[ic] = v;
      }
  return out;
}

}  // namespace rayonet::reference
