#include <string>

#include "core/ops/gemm.hpp"
#include "tests/testing.hpp"

namespace rayonet {

// The layout that kernels/gemm_mask_layout.h gives host and kernel: a word per 8 rows and 32
// columns, one more word per started 32 columns.
TEST(GemmMaskLayout, HostWordsFollowTheSharedLayout) {
  NonzeroMask m;
  m.rows = 17;
  m.cols = 33;
  EXPECT_EQ(m.words_per_row_tile(), 2);
  EXPECT_EQ(m.row_tiles(), 3);
  m.cols = 32;
  EXPECT_EQ(m.words_per_row_tile(), 1);
}

// gemm.cl refuses to compile with tiles whose height is not a mask word's (its #error), rather
// than reading or writing words of another layout: every program can write an output mask
// (an epilogue bit), with A's mask read or not.
TEST(GemmMaskLayout, KernelRefusesTilesOfAnotherHeight) {
  Context& ctx = testing::device();
  for (const char* options : {"-DTM=4", "-DA_MASK=1 -DTM=16"}) {
    try {
      ctx.kernel("gemm.cl", "gemm_tiled", options);
      ADD_FAILURE() << "gemm.cl compiled with " << options;
    } catch (const BuildError& e) {
      EXPECT_NE(std::string(e.what()).find("GEMM_MASK_ROWS"), std::string::npos) << e.what();
    }
  }
  EXPECT_NO_THROW(ctx.kernel("gemm.cl", "gemm_tiled", "-DA_MASK=1 -DTM=8"));
}

}  // namespace rayonet
