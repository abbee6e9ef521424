/* The layout of the GEMM's nonzero masks, shared by the host (NonzeroMask, core/ops/gemm.hpp)
 * and kernels/gemm.cl, which includes it: bit j of word r * GEMM_MASK_WORDS(cols) + w is set
 * when one of rows [GEMM_MASK_ROWS * r, GEMM_MASK_ROWS * (r + 1)) of a [rows, cols] matrix
 * holds a nonzero in column GEMM_MASK_WORD_COLUMNS * w + j. One word covers one 32-column
 * tile of gemm_tiled (16 * TNV columns at TNV = 2) and its 8 rows (TM), so the work-item that
 * stores a tile writes its word, and a row tile of A is skipped a word at a time. Both
 * sides check that: static_asserts in core/ops/gemm.cpp, #error in kernels/gemm.cl. */
#ifndef RAYONET_GEMM_MASK_LAYOUT_H
#define RAYONET_GEMM_MASK_LAYOUT_H

#define GEMM_MASK_ROWS 8           /* rows of a matrix one mask word covers */
#define GEMM_MASK_WORD_COLUMNS 32  /* columns one mask word covers, one bit each */
/* Mask words per row tile of a matrix of `cols` columns. */
#define GEMM_MASK_WORDS(cols) (((cols) + GEMM_MASK_WORD_COLUMNS - 1) / GEMM_MASK_WORD_COLUMNS)

#endif
