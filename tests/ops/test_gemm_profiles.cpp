// The gpu profile's GEMM (gemm_local, tiles in __local memory) against the cpu profile's
// (gemm_tiled) on the same device: both add each output's terms in increasing k with one fma
// each, so the products agree bit for bit; only the sigmoid's exp may differ in the last place.
// gemm_tiled's two work-group shapes compute the same tiles in the same order, and its passes
// over K (gemm_pass_rows) the same sums, so they agree bit for bit too.
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>

#include "core/ops/gemm.hpp"
#include "tests/testing.hpp"

namespace rayonet {

namespace {

// A context on the test device with RAYONET_DEVICE_PROFILE=profile, made once and kept (see
// testing::device() for why it is never destroyed). The map is never destroyed either: its
// destructor at exit would leave the contexts unreachable, a leak to LeakSanitizer.
Context& context_with(const std::string& profile) {
  static auto* contexts = new std::map<std::string, Context*>;
  Context*& ctx = (*contexts)[profile];
  if (!ctx) {
    testing::ScopedVariable forced("RAYONET_DEVICE_PROFILE", profile);
    ctx = new Context(testing::device().device(), ContextOptions{});
  }
  return *ctx;
}

struct ProfileCase {
  int m, n, k, batch;
  bool ta, tb;
  float alpha, beta;
  bool bias, relu, scale, out2, sigmoid;
  bool row_bias = false;  // a per-row bias (where bias is false)
};

struct Outputs {
  std::vector<float> c, out2;
};

Outputs run_case(Context& ctx, const ProfileCase& p) {
  const std::int64_t a_size = std::int64_t{p.m} * p.k, b_size = std::int64_t{p.k} * p.n;
  const std::int64_t c_size = std::int64_t{p.m} * p.n;
  const Tensor a = Tensor::from_host(ctx, {p.batch * a_size}, testing::random_vector(p.batch * a_size, 1));
  const Tensor b = Tensor::from_host(ctx, {p.batch * b_size}, testing::random_vector(p.batch * b_size, 2));
  Tensor c = Tensor::from_host(ctx, {p.batch * c_size}, testing::random_vector(p.batch * c_size, 3));
  const Tensor bias = Tensor::from_host(ctx, {p.n}, testing::random_vector(p.n, 4));
  const Tensor row_bias = Tensor::from_host(ctx, {p.m}, testing::random_vector(p.m, 7));
  const Tensor scale = Tensor::from_host(ctx, {p.n}, testing::random_vector(p.n, 5, 0.5f, 2.0f));
  const Tensor shift = Tensor::from_host(ctx, {p.n}, testing::random_vector(p.n, 6));
  Tensor out2 = Tensor::zeros(ctx, {p.batch * c_size});
  GemmEpilogue e;
  e.bias = p.bias ? &bias : nullptr;
  e.row_bias = p.row_bias ? &row_bias : nullptr;
  e.relu = p.relu;
  e.scale = p.scale ? &scale : nullptr;
  e.sigmoid = p.sigmoid;
  if (p.out2) {
    e.out2 = &out2;
    e.out2_scale = &scale;
    e.out2_shift = &shift;
  }
  GemmShape s;
  s.m = p.m;
  s.n = p.n;
  s.k = p.k;
  s.trans_a = p.ta ? Transpose::Yes : Transpose::No;
  s.trans_b = p.tb ? Transpose::Yes : Transpose::No;
  s.alpha = p.alpha;
  s.beta = p.beta;
  const MatrixRef ar{&a.buffer(), 0, p.ta ? p.m : p.k}, br{&b.buffer(), 0, p.tb ? p.k : p.n}, cr{&c.buffer(), 0, p.n};
  gemm_strided_batched(ctx, s, ar, a_size, br, b_size, cr, c_size, p.batch, e);
  return {c.to_host(ctx), out2.to_host(ctx)};
}

bool same_bits(const std::vector<float>& x, const std::vector<float>& y) {
  return x.size() == y.size() && std::memcmp(x.data(), y.data(), x.size() * sizeof(float)) == 0;
}

// The cases every test below runs: partial and whole tiles, both transposes, batches, split K.
const ProfileCase kCases[] = {
    // m, n, k, batch, ta, tb, alpha, beta, bias, relu, scale, out2, sigmoid[, row_bias]
    {37, 45, 70, 1, false, false, 1.0f, 0.0f, false, false, false, false, false},  // partial tiles, packed B
    {64, 128, 64, 1, false, false, 0.5f, 0.0f, true, true, false, false, false},   // whole tiles
    {130, 96, 33, 1, true, false, 1.0f, 0.75f, true, false, false, false, false},  // op(A) transposed, beta
    {20, 200, 50, 1, false, true, 1.0f, 0.0f, false, true, true, true, false},     // op(B) transposed, scale, out2
    {9, 17, 3, 3, true, true, 2.0f, -1.0f, true, false, false, false, false},      // batched, one tile
    {8, 32, 5000, 2, false, false, 1.0f, 0.5f, true, true, false, false, false},   // split K
    {16, 256, 4200, 1, false, false, 1.0f, 0.0f, false, false, false, false, false},  // B read in place, split K
    {33, 40, 20, 1, false, false, 1.0f, 0.0f, true, false, false, false, true},    // sigmoid
    {75, 300, 700, 1, true, false, 1.0f, 0.0f, true, true, false, true, false},    // row tiles past one group
    {29, 70, 40, 2, false, false, 1.0f, 0.5f, false, true, false, false, false, true},    // per-row bias, batched
    {24, 36, 4500, 1, false, false, 1.0f, 0.0f, false, false, false, false, false, true},  // per-row bias, split K
};

// A cpu profile file `name` with the given "parameters" members (JSON); its path, in a folder
// kept for the process.
std::string cpu_profile_file(const std::string& name, const std::string& parameters) {
  static const std::string dir = testing::fresh_temp_dir("gemm_profiles");
  const std::string path = dir + "/" + name + ".json";
  std::ofstream(path) << "{\"class\": \"cpu\", \"parameters\": {" << parameters << "}}";
  return path;
}

// A cpu profile whose gemm_tiled groups always run along N (panel_groups false) or always
// along M.
std::string groups_profile(bool along_m) {
  return cpu_profile_file(along_m ? "along_m" : "along_n", "\"gemm_panel_group_max_k\": " +
                                                               std::to_string(along_m ? 1000000 : 0) +
                                                               ", \"gemm_panel_group_min_b_kib\": 0");
}

// A cpu profile whose gemm_tiled tiles take passes of `rows` rows.
std::string pass_rows_profile(int rows) {
  return cpu_profile_file("rows" + std::to_string(rows), "\"gemm_pass_rows\": " + std::to_string(rows));
}

}  // namespace

TEST(GemmProfiles, PassesOfFewerRowsMatchOnePass) {
  Context& one_pass = context_with(pass_rows_profile(8));
  ASSERT_EQ(one_pass.profile().gemm_pass_rows, 8);
  for (const ProfileCase& p : kCases) {
    const Outputs want = run_case(one_pass, p);
    for (const int rows : {4, 2, 1}) {
      Context& passes = context_with(pass_rows_profile(rows));
      ASSERT_EQ(passes.profile().gemm_pass_rows, rows);
      SCOPED_TRACE(::testing::Message() << rows << "-row passes, " << p.m << " x " << p.n << " x " << p.k
                                        << " batch " << p.batch);
      const Outputs got = run_case(passes, p);
      EXPECT_TRUE(same_bits(got.c, want.c)) << testing::all_close(got.c, want.c, 0, 0).message();
      EXPECT_TRUE(same_bits(got.out2, want.out2)) << testing::all_close(got.out2, want.out2, 0, 0).message();
    }
  }
}

TEST(GemmProfiles, PanelGroupsMatchRowTileGroups) {
  Context& along_n = context_with(groups_profile(false));
  Context& along_m = context_with(groups_profile(true));
  ASSERT_EQ(along_n.profile().gemm_panel_group_max_k, 0);
  ASSERT_EQ(along_m.profile().gemm_panel_group_max_k, 1000000);
  for (const ProfileCase& p : kCases) {
    SCOPED_TRACE(::testing::Message() << p.m << " x " << p.n << " x " << p.k << " batch " << p.batch);
    const Outputs n_groups = run_case(along_n, p);
    const Outputs m_groups = run_case(along_m, p);
    EXPECT_TRUE(same_bits(m_groups.c, n_groups.c)) << testing::all_close(m_groups.c, n_groups.c, 0, 0).message();
    EXPECT_TRUE(same_bits(m_groups.out2, n_groups.out2))
        << testing::all_close(m_groups.out2, n_groups.out2, 0, 0).message();
  }
}

TEST(GemmProfiles, LocalTilesMatchRegisterTiles) {
  ASSERT_EQ(context_with("gpu").profile().gemm_local, 1);
  ASSERT_EQ(context_with("cpu").profile().gemm_local, 0);
  for (const ProfileCase& p : kCases) {
    SCOPED_TRACE(::testing::Message() << p.m << " x " << p.n << " x " << p.k << " batch " << p.batch);
    const Outputs tiled = run_case(context_with("cpu"), p);
    const Outputs local = run_case(context_with("gpu"), p);
    if (p.sigmoid) {
      EXPECT_TRUE(testing::all_close(local.c, tiled.c, 1e-6, 1e-6));
    } else {
      EXPECT_TRUE(same_bits(local.c, tiled.c)) << testing::all_close(local.c, tiled.c, 0, 0).message();
    }
    EXPECT_TRUE(same_bits(local.out2, tiled.out2)) << testing::all_close(local.out2, tiled.out2, 0, 0).message();
  }
}

}  // namespace rayonet
