// The -D options that kernels/gemm.cl and kernels/gemm_local.cl share (core/ops/gemm.cpp
// passes them all), with their defaults for a program built without them: only what shapes
// the product's inner loop. TN is the width of op(B)'s tiles (panels) in memory. The
// epilogue's parts are a runtime argument (gemm_epilogue.h). Included, not built on its own.
#ifndef TRANS_A
#define TRANS_A 0
#endif
#ifndef TRANS_B
#define TRANS_B 0
#endif
#ifndef TNV
#define TNV 2
#endif
#define TN (16 * TNV)

#include "gemm_epilogue.h"
