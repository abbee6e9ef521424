/* The parts of a GEMM's epilogue, as bits of the `epilogue` argument of gemm_tiled,
 * gemm_local and gemm_reduce (kernels/gemm.cl, gemm_local.cl), shared by the host
 * (core/ops/gemm.cpp sets them from a GemmEpilogue) and the kernels, which include it. They
 * are arguments, not -D options: they act only after the K loop, so one program per
 * inner-loop variant serves every epilogue. Applied in this order (see gemm_tiled). */
#ifndef RAYONET_GEMM_EPILOGUE_H
#define RAYONET_GEMM_EPILOGUE_H

#define GEMM_EPILOGUE_SCALE 1     /* the product times col_scale[n], before beta * C */
#define GEMM_EPILOGUE_BIAS 2      /* + bias[n] */
#define GEMM_EPILOGUE_RELU 4      /* max(v, 0) */
#define GEMM_EPILOGUE_SIGMOID 8   /* stores 1 / (1 + exp(-v)) */
#define GEMM_EPILOGUE_OUT2 16     /* also stores relu(out2_scale[n] * v + out2_shift[n]) into out2 */
#define GEMM_EPILOGUE_OUT_MASK 32 /* writes the NonzeroMask of the stored result (gemm_tiled only) */
#define GEMM_EPILOGUE_ROW_BIAS 64 /* + bias[m], one value per row, where _BIAS adds one per column */

#endif
