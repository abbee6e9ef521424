// SPEC.md section 3, step 2: resampling the network's frustum of occupancy probabilities to a
// regular grid in camera x / y / depth.
//
// Input layout: probs[(v * S + u) * M + k], i.e. the network's [rays, samples] output with ray
// index v * S + u; ray (u, v) passes through image point (u / (S-1), v / (S-1)) in [0, 1]^2
// (u along the image x axis) and has direction ((2u' - 1) / f, (2v' - 1) / f, 1); sample k
// lies at depth d_k = d_min + k * (d_max - d_min) / (M - 1).
//
// Output: a ScalarGrid of nx x ny x M. Grid column i has regular coordinate
// gu = 2 * i / (nx - 1) - 1 in [-1, 1], the camera x = gu * d_max / f of the far plane's
// extent (likewise j -> gv -> y); slice k is depth d_k. The camera point (x, d_k) lies on the
// ray with 2u' - 1 = gu * d_max / d_k, so slice k is sampled bilinearly (align-corners, the
// ray grid's own spacing) at u' = (gu * d_max / d_k + 1) / 2, v' likewise. Points whose u' or
// v' falls outside [0, 1] see no ray and get 0 (no blending with a zero border).
#pragma once

#include <vector>

#include "core/geometry/grid.hpp"

namespace rayonet {

struct FrustumDepths {
  float d_min = 0.63f;  // SPEC defaults
  float d_max = 2.16f;
  float depth(int k, int samples) const { return d_min + (d_max - d_min) * k / static_cast<float>(samples - 1); }
};

// probs holds S * S * M values (layout above); S >= 2, M >= 2, nx, ny >= 2. num_threads 0
// uses every hardware thread; the result does not depend on it.
ScalarGrid frustum_to_grid(const std::vector<float>& probs, int S, int M, int nx, int ny,
                           const FrustumDepths& depths = {}, int num_threads = 0);

}  // namespace rayonet
