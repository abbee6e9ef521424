// The -D options that kernels/gemm.cl and kernels/gemm_local.cl share (core/ops/gemm.cpp
// passes them all), with their defaults for a program built without them; TN is the width of
// op(B)'s tiles (panels) in memory. Included, not built on its own.
#ifndef TRANS_A
#define TRANS_A 0
#endif
#ifndef TRANS_B
#define TRANS_B 0
#endif
#ifndef HAS_BIAS
#define HAS_BIAS 0
#endif
#ifndef RELU
#define RELU 0
#endif
#ifndef SIGMOID
#define SIGMOID 0
#endif
#ifndef HAS_SCALE
#define HAS_SCALE 0
#endif
#ifndef OUT2
#define OUT2 0
#endif
#ifndef TNV
#define TNV 2
#endif
#define TN (16 * TNV)
