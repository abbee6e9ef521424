// The kernel families `rayonet tune` tunes, each on the shapes the network runs (the GEMM
// shapes of bench/bench_gemm.cpp and the encoder's convolutions at 224 x 224; the decoder's
// CBN and the encoder's batch norm), and the candidate parameter sets of each.
#pragma once

#include <vector>

#include "core/tune/tuner.hpp"

namespace rayonet::tune {

// GEMM: gemm_tiled (gemm_local 0) and gemm_local's tile, depth and work-group shapes.
// quick: two smaller products and three candidates.
Family gemm_family(Context& ctx, bool quick);

// Batch norm and CBN: the elementwise kernels' vector width, rows per work-item and group
// tile, and the per-channel kernels' group size. quick: one smaller case, three candidates.
Family norm_family(Context& ctx, bool quick);

// Every family, in the order they are tuned.
std::vector<Family> model_families(Context& ctx, bool quick);

}  // namespace rayonet::tune
