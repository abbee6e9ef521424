// Nearest neighbours among a fixed set of 3D points: a k-d tree (nanoflann), queried on
// several threads. Chamfer distance, normal consistency and F-score (core/eval/metrics) are
// built on it.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

namespace rayonet {

struct NearestResult {
  std::vector<std::uint32_t> index;  // per query: the nearest point of the set
  std::vector<double> distance;      // per query: its Euclidean distance
};

class NearestNeighbors {
 public:
  // points: n > 0 points as x, y, z triples, taken over by the tree. Throws Error when empty
  // or not a multiple of 3.
  explicit NearestNeighbors(std::vector<float> points);
  ~NearestNeighbors();
  NearestNeighbors(NearestNeighbors&&) noexcept;
  NearestNeighbors& operator=(NearestNeighbors&&) noexcept;

  std::size_t size() const;

  // The nearest point for each query (x, y, z triples); exact, not approximate. When several
  // points are equally near, which one is returned is unspecified. threads <= 0 uses every
  // hardware thread; the result does not depend on the thread count.
  NearestResult nearest(const std::vector<float>& queries, int threads = 0) const;

 private:
  struct Tree;
  std::unique_ptr<Tree> tree_;
};

}  // namespace rayonet
