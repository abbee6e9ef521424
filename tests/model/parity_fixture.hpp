// The tiny-config parity fixture written by tests/reference/make_fixtures.py: the reference
// model's initial state_dict ("param.*"), inputs ("in.*"), outputs ("out.*"), gradients
// ("grad.*") and running statistics after one train step ("running.*").
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "core/io/safetensors.hpp"
#include "core/model/weights.hpp"

namespace rayonet::testing {

inline const TensorFile& parity_fixture() {
  static const TensorFile* file =
      new TensorFile(load_safetensors(std::string(RAYONET_SOURCE_DIR) + "/tests/fixtures/tiny_model_parity.safetensors"));
  return *file;
}

inline const HostTensor& fixture_tensor(const std::string& name) {
  const HostTensor* t = parity_fixture().find(name);
  if (!t) throw Error("the fixture has no tensor " + name);
  return *t;
}

// The reference model's initial state_dict, under its own names.
inline TensorFile fixture_state_dict() {
  TensorFile state;
  for (const auto& t : parity_fixture().tensors)
    if (t.name.rfind("param.", 0) == 0) {
      state.tensors.push_back(t);
      state.tensors.back().name = t.name.substr(6);
    }
  return state;
}

inline void load_fixture_state(Context& ctx, ModelWeights& w) { w.load_tensor_file(ctx, fixture_state_dict()); }

// The measures the parity tests print: the largest |v| and the largest |a - b| over the
// elements both have.
inline double max_abs(const std::vector<float>& v) {
  double m = 0;
  for (float x : v) m = std::max(m, static_cast<double>(std::fabs(x)));
  return m;
}
inline double max_abs_diff(const std::vector<float>& a, const std::vector<float>& b) {
  double m = 0;
  for (std::size_t i = 0; i < a.size() && i < b.size(); ++i)
    m = std::max(m, std::fabs(static_cast<double>(a[i]) - static_cast<double>(b[i])));
  return m;
}

}  // namespace rayonet::testing
