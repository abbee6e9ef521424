// Shared helpers for the test suite: one device context per test process, seeded random
// inputs, and comparisons that report the worst element.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "core/tensor.hpp"
#include "runtime/context.hpp"

namespace rayonet::testing {

// The device the tests run on: RAYONET_DEVICE if set, else the default (PoCL here).
// Deliberately never destroyed: PoCL's compiler (LLVM) registers exit handlers when it first
// compiles, after this context exists, so destroying a static context at exit would release
// programs into an already torn-down LLVM (a segfault seen at exit with a cold kernel cache).
inline Context& device() {
  static Context* ctx = new Context;
  return *ctx;
}

// A unique, empty folder under the system temp dir (the caller removes it).
inline std::string fresh_temp_dir(const std::string& name) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() /
                       ("rayonet-test-" + name + "-" + std::to_string(::getpid()) + "-" +
                        std::to_string(std::chrono::steady_clock::now().time_since_epoch().count()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

// Sets an environment variable (or unsets it, for nullopt) for one scope, restoring it after.
class ScopedVariable {
 public:
  ScopedVariable(std::string name, const std::optional<std::string>& value) : name_(std::move(name)) {
    if (const char* old = std::getenv(name_.c_str())) old_ = old;
    set(value);
  }
  ~ScopedVariable() { set(old_); }
  ScopedVariable(const ScopedVariable&) = delete;
  ScopedVariable& operator=(const ScopedVariable&) = delete;

 private:
  void set(const std::optional<std::string>& value) {
    if (value) setenv(name_.c_str(), value->c_str(), 1);
    else unsetenv(name_.c_str());
  }
  std::string name_;
  std::optional<std::string> old_;
};

// n values uniform in [lo, hi) from a fixed seed, so failures reproduce.
inline std::vector<float> random_vector(std::size_t n, std::uint32_t seed, float lo = -1.0f, float hi = 1.0f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> dist(lo, hi);
  std::vector<float> v(n);
  for (float& x : v) x = dist(rng);
  return v;
}

// The channels-last order [N, H, W, C] of NCHW values [N, C, H, W] (any element type).
template <class T>
std::vector<T> channels_last(const std::vector<T>& nchw, std::int64_t n, std::int64_t c, std::int64_t h,
                             std::int64_t w) {
  std::vector<T> out(nchw.size());
  for (std::int64_t i = 0; i < n; ++i)
    for (std::int64_t ch = 0; ch < c; ++ch)
      for (std::int64_t q = 0; q < h * w; ++q)
        out[static_cast<std::size_t>((i * h * w + q) * c + ch)] = nchw[static_cast<std::size_t>((i * c + ch) * h * w + q)];
  return out;
}

// Passes when |actual - expected| <= atol + rtol * |expected| for every element; otherwise
// reports the count of failures and the worst element.
template <class Expected>
::testing::AssertionResult all_close(const std::vector<float>& actual, const std::vector<Expected>& expected,
                                     double atol, double rtol) {
  if (actual.size() != expected.size())
    return ::testing::AssertionFailure() << "size " << actual.size() << " != expected size " << expected.size();
  std::size_t bad = 0, worst = 0;
  double worst_excess = -1;
  for (std::size_t i = 0; i < actual.size(); ++i) {
    const double e = static_cast<double>(expected[i]);
    const double err = std::fabs(static_cast<double>(actual[i]) - e);
    const double excess = err - (atol + rtol * std::fabs(e));
    if (!(excess <= 0)) ++bad;  // also catches NaN
    if (!(excess <= worst_excess)) {
      worst_excess = excess;
      worst = i;
    }
  }
  if (bad == 0) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << bad << " of " << actual.size() << " elements differ; worst at [" << worst
                                       << "]: " << actual[worst] << " vs expected " << expected[worst]
                                       << " (atol " << atol << ", rtol " << rtol << ")";
}

// The message of the Error `f` throws; fails the test when it throws none.
template <class F>
std::string error_of(F f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "no Error thrown";
  return "";
}

}  // namespace rayonet::testing
