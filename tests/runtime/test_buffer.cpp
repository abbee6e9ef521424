#include <numeric>

#include "tests/testing.hpp"

namespace rayonet {

using testing::device;

TEST(Buffer, RoundTripsWholeBuffers) {
  Context& ctx = device();
  for (std::size_t n : {1u, 7u, 33u, 257u, 100003u}) {
    const auto host = testing::random_vector(n, static_cast<std::uint32_t>(n));
    Buffer<float> b = ctx.upload(host);
    EXPECT_EQ(b.size(), n);
    EXPECT_EQ(ctx.download(b), host) << "n = " << n;
  }
}

TEST(Buffer, SubRangesReadAndWriteOnlyTheirElements) {
  Context& ctx = device();
  std::vector<int> host(1000);
  std::iota(host.begin(), host.end(), 0);
  Buffer<int> whole = ctx.upload(host);
  Buffer<int> middle = whole.slice(100, 37);
  EXPECT_EQ(middle.offset(), 100u);
  const std::vector<int> got = ctx.download(middle);
  ASSERT_EQ(got.size(), 37u);
  for (int i = 0; i < 37; ++i) EXPECT_EQ(got[i], 100 + i);

  const std::vector<int> patch(37, -1);
  ctx.write(middle, patch.data());
  const std::vector<int> after = ctx.download(whole);
  for (int i = 0; i < 1000; ++i) EXPECT_EQ(after[i], (i >= 100 && i < 137) ? -1 : i) << i;

  // A slice of a slice addresses the right elements.
  Buffer<int> inner = middle.slice(5, 3);
  EXPECT_EQ(inner.offset(), 105u);
  ctx.fill(inner, 7);
  const std::vector<int> filled = ctx.download(whole.slice(100, 10));
  EXPECT_EQ(filled, (std::vector<int>{-1, -1, -1, -1, -1, 7, 7, 7, -1, -1}));
}

TEST(Buffer, SliceOutsideTheBufferIsAnError) {
  Buffer<float> b = device().alloc<float>(10);
  EXPECT_THROW(b.slice(8, 3), Error);
  EXPECT_THROW(b.slice(11, 0), Error);
  EXPECT_NO_THROW(b.slice(10, 0));
}

TEST(Buffer, DeviceCopyAndKernelOffsets) {
  Context& ctx = device();
  const auto x = testing::random_vector(300, 1), y = testing::random_vector(300, 2);
  Buffer<float> dx = ctx.upload(x), dy = ctx.upload(y);
  Buffer<float> copy = ctx.alloc<float>(300);
  ctx.copy(dy, copy);
  EXPECT_EQ(ctx.download(copy), y);
  EXPECT_THROW(ctx.copy(dx.slice(0, 3), copy), Error);

  // saxpy on elements [50, 250) through kernel offsets.
  cl_kernel k = ctx.kernel("selftest.cl", "saxpy");
  ctx.launch(k, {200}, {64}, 200, 3.0f, dx, 50, dy, 50);
  const auto out = ctx.download(dy);
  for (int i = 0; i < 300; ++i) {
    const float want = (i >= 50 && i < 250) ? std::fma(3.0f, x[i], y[i]) : y[i];
    EXPECT_FLOAT_EQ(out[i], want) << i;
  }
}

TEST(Allocator, ReusesFreedBlocksAndTracksPeak) {
  Context ctx("", ContextOptions{"off", false});  // a fresh allocator with clean counters
  Allocator& a = ctx.allocator();
  const std::size_t one_mib = 1 << 20;
  {
    Buffer<float> b1 = ctx.alloc<float>(one_mib / 4);  // 1 MiB
    Buffer<float> b2 = ctx.alloc<float>(one_mib / 2);  // 2 MiB
    auto s = a.stats();
    EXPECT_EQ(s.bytes_in_use, 3 * one_mib);
    EXPECT_EQ(s.peak_bytes_in_use, 3 * one_mib);
    EXPECT_EQ(s.device_allocations, 2u);
    EXPECT_EQ(s.reuses, 0u);
  }
  auto s = a.stats();
  EXPECT_EQ(s.bytes_in_use, 0u);
  EXPECT_EQ(s.bytes_cached, 3 * one_mib);
  EXPECT_EQ(s.peak_bytes_in_use, 3 * one_mib);

  cl_mem first = nullptr;
  {
    Buffer<float> again = ctx.alloc<float>(one_mib / 4);  // same size: served from the cache
    first = again.mem();
    s = a.stats();
    EXPECT_EQ(s.device_allocations, 2u);
    EXPECT_EQ(s.reuses, 1u);
    EXPECT_EQ(s.bytes_in_use, one_mib);
    EXPECT_EQ(s.peak_bytes_in_use, 3 * one_mib);  // the peak stays
  }
  {
    Buffer<float> same = ctx.alloc<float>(one_mib / 4);
    EXPECT_EQ(same.mem(), first);  // the very block comes back
  }
  a.reset_peak();
  EXPECT_EQ(a.stats().peak_bytes_in_use, 0u);
  a.release_cached();
  EXPECT_EQ(a.stats().bytes_cached, 0u);
  // A view keeps its block alive after the original handle is gone.
  Buffer<float> view;
  {
    Buffer<float> owner = ctx.alloc<float>(64);
    view = owner.slice(8, 8);
  }
  EXPECT_EQ(a.stats().bytes_in_use, 256u);
}

TEST(Allocator, RoundsSizesToShareBlocks) {
  EXPECT_EQ(Allocator::rounded_size(1), 256u);
  EXPECT_EQ(Allocator::rounded_size(256), 256u);
  EXPECT_EQ(Allocator::rounded_size(257), 512u);
  const std::size_t big = 3 * (1u << 20) + 1;
  const std::size_t r = Allocator::rounded_size(big);
  EXPECT_GE(r, big);
  EXPECT_LT(r - big, (4u << 20) / 8);  // waste below 1/8 of the next power of two
  EXPECT_EQ(r % 256, 0u);
}

TEST(Allocator, ImpossibleRequestIsOutOfMemoryNotACrash) {
  Context& ctx = device();
  const std::size_t too_many = static_cast<std::size_t>(ctx.device().max_alloc_bytes / sizeof(float)) + 1024;
  try {
    ctx.alloc<float>(too_many);
    FAIL() << "expected OutOfMemoryError";
  } catch (const OutOfMemoryError& e) {
    EXPECT_NE(std::string(e.what()).find("MiB"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(ctx.device().name), std::string::npos) << e.what();
  }
}

}  // namespace rayonet
