#include <climits>

#include "core/ops/int_cast.hpp"
#include "tests/testing.hpp"

namespace rayonet {

// Sizes that do not fit a kernel's int, or negative work sizes, fail instead of wrapping.
TEST(IntCast, NarrowsOnlyValuesThatFit) {
  EXPECT_EQ(to_int(INT_MAX), INT_MAX);
  EXPECT_EQ(to_int(INT_MIN), INT_MIN);
  EXPECT_THROW(to_int(std::int64_t{INT_MAX} + 1), Error);
  EXPECT_THROW(to_int(std::int64_t{INT_MIN} - 1), Error);
  EXPECT_EQ(to_size(0), 0u);
  EXPECT_EQ(to_size(std::int64_t{1} << 40), std::size_t{1} << 40);
  EXPECT_THROW(to_size(-1), Error);
}

}  // namespace rayonet
