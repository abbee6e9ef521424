#include "core/ops/concat.hpp"
#include "tests/reference/concat.hpp"
#include "tests/reference/numeric_grad.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace {

// The shape of parts concatenated along dimension 1.
Shape concatenated(const std::vector<Shape>& parts) {
  Shape s = parts[0];
  s[1] = 0;
  for (const Shape& p : parts) s[1] += p[1];
  return s;
}

// Concatenates random parts on the device, checks the result and its split against the
// reference; both are plain copies, so equality is exact. The parts and the whole are views at
// an offset inside larger buffers, as real activations often are.
void check_round_trip(const std::vector<Shape>& shapes) {
  Context& ctx = testing::device();
  const Shape whole_shape = concatenated(shapes);
  const std::size_t rows = static_cast<std::size_t>(whole_shape[0]);
  std::vector<Tensor> parts, dparts;
  std::vector<std::vector<double>> host_parts;
  std::vector<std::size_t> widths;
  for (std::size_t i = 0; i < shapes.size(); ++i) {
    const std::size_t n = static_cast<std::size_t>(shape_numel(shapes[i]));
    const auto v = testing::random_vector(n + 3, 170 + static_cast<std::uint32_t>(i));
    Tensor padded = Tensor::from_host(ctx, {static_cast<std::int64_t>(n + 3)}, v);
    parts.push_back(Tensor(shapes[i], padded.buffer().slice(3, n)));
    dparts.push_back(Tensor::empty(ctx, shapes[i]));
    host_parts.push_back(reference::to_double(std::vector<float>(v.begin() + 3, v.end())));
    widths.push_back(n / rows);
  }
  const std::size_t total = static_cast<std::size_t>(shape_numel(whole_shape));
  Tensor whole_buffer = Tensor::empty(ctx, {static_cast<std::int64_t>(total + 5)});
  Tensor out(whole_shape, whole_buffer.buffer().slice(5, total));
  concat_columns_forward(ctx, parts, out);
  concat_columns_backward(ctx, out, dparts);
  const auto want = reference::concat_forward(host_parts, widths, rows);
  EXPECT_TRUE(testing::all_close(out.to_host(ctx), want, 0, 0));
  const auto want_split = reference::concat_backward(want, widths, rows);
  for (std::size_t i = 0; i < shapes.size(); ++i)
    EXPECT_TRUE(testing::all_close(dparts[i].to_host(ctx), want_split[i], 0, 0)) << "part " << i;
}

}  // namespace

TEST(Concat, ColumnsRoundTrip) {
  check_round_trip({{7, 2}, {7, 256}});
  check_round_trip({{33, 1}, {33, 7}, {33, 3}});
  check_round_trip({{1, 1}});
}

// The network's concatenations and splits at the sizes it runs them.
TEST(Concat, NetworkSizesRoundTrip) {
  check_round_trip({{8 * 1024, 2}, {8 * 1024, 256}});  // concat(p, C_p) -> 258, a training batch
  check_round_trip({{8, 256}, {8, 1}});                // the condition c = (z, s)
  check_round_trip({{256, 64}, {256, 64}, {256, 128}, {256, 256}});  // conv_local's weight by source
}

// The reference split is the gradient of <concat(parts), g> (linear: exact up to rounding).
TEST(Concat, ReferenceBackwardMatchesFiniteDifferences) {
  const std::vector<std::size_t> widths{2, 3};
  const std::size_t rows = 3;
  const auto a = reference::to_double(testing::random_vector(rows * 2, 181));
  const auto b = reference::to_double(testing::random_vector(rows * 3, 182));
  const auto g = reference::to_double(testing::random_vector(rows * 5, 183));
  const auto dparts = reference::concat_backward(g, widths, rows);
  const auto fd_a = reference::numeric_gradient(
      [&](const std::vector<double>& as) {
        return reference::dot(reference::concat_forward({as, b}, widths, rows), g);
      },
      a);
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(fd_a[i], dparts[0][i], 1e-8) << i;
}

TEST(Concat, RejectsMismatchedParts) {
  Context& ctx = testing::device();
  Tensor out = Tensor::zeros(ctx, {4, 5}), a = Tensor::zeros(ctx, {4, 2}), b = Tensor::zeros(ctx, {4, 3});
  Tensor short_b = Tensor::zeros(ctx, {3, 3}), wide_b = Tensor::zeros(ctx, {4, 4}),
         empty_b = Tensor::zeros(ctx, {4, 0});
  EXPECT_THROW(concat_columns_forward(ctx, {a, short_b}, out), Error);  // rows differ
  EXPECT_THROW(concat_columns_forward(ctx, {a, wide_b}, out), Error);   // widths add up to 6
  EXPECT_THROW(concat_columns_forward(ctx, {a, empty_b, b}, out), Error);
  EXPECT_THROW(concat_columns_forward(ctx, {}, out), Error);
  EXPECT_THROW(concat_columns_forward(ctx, {a.view({4, 2, 1, 1}), b}, out), Error);  // rank
  std::vector<Tensor> dparts{a, short_b};
  EXPECT_THROW(concat_columns_backward(ctx, out, dparts), Error);
}

}  // namespace rayonet
