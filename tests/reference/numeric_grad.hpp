// Central finite differences, for checking the double-precision backward references.
#pragma once

#include <cstddef>
#include <vector>

namespace rayonet::reference {

inline std::vector<double> to_double(const std::vector<float>& v) { return {v.begin(), v.end()}; }

// grad[i] = (f(x + h e_i) - f(x - h e_i)) / (2 h) for a scalar function f of a vector.
// In double with h = 1e-6 the error is about h^2 |f'''| + 1e-16 |f| / h, i.e. < 1e-8 for the
// smooth, O(1)-sized functions the tests build.
template <class F>
std::vector<double> numeric_gradient(F&& f, std::vector<double> x, double h = 1e-6) {
  std::vector<double> grad(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double xi = x[i];
    x[i] = xi + h;
    const double up = f(x);
    x[i] = xi - h;
    const double down = f(x);
    x[i] = xi;
    grad[i] = (up - down) / (2 * h);
  }
  return grad;
}

// sum_i a[i] * b[i]: turns a vector function into the scalar <f(x), g> whose gradient is the
// backward of f applied to the upstream gradient g.
inline double dot(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

}  // namespace rayonet::reference
