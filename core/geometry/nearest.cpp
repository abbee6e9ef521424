#include "core/geometry/nearest.hpp"

#include <cmath>
#include <nanoflann.hpp>
#include <string>

#include "core/geometry/parallel.hpp"
#include "runtime/error.hpp"

namespace rayonet {

namespace {

// The dataset adaptor nanoflann asks for: the points, by index and coordinate.
struct PointSet {
  std::vector<float> xyz;

  std::size_t kdtree_get_point_count() const { return xyz.size() / 3; }
  float kdtree_get_pt(std::size_t i, std::size_t dim) const { return xyz[3 * i + dim]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;  // nanoflann computes the bounding box
  }
};

// Squared distances accumulate in double; coordinates stay float.
using KdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, PointSet, double>, PointSet, 3>;

}  // namespace

struct NearestNeighbors::Tree {
  explicit Tree(std::vector<float> points) : set{std::move(points)}, index(3, set) {}

  PointSet set;  // before index: the tree refers to it
  KdTree index;
};

NearestNeighbors::NearestNeighbors(std::vector<float> points) {
  if (points.empty() || points.size() % 3 != 0)
    throw Error("nearest neighbours: need x, y, z triples of at least one point, got " + std::to_string(points.size()) +
                " values");
  tree_ = std::make_unique<Tree>(std::move(points));
}

NearestNeighbors::~NearestNeighbors() = default;
NearestNeighbors::NearestNeighbors(NearestNeighbors&&) noexcept = default;
NearestNeighbors& NearestNeighbors::operator=(NearestNeighbors&&) noexcept = default;

std::size_t NearestNeighbors::size() const { return tree_->set.kdtree_get_point_count(); }

NearestResult NearestNeighbors::nearest(const std::vector<float>& queries, int threads) const {
  if (queries.size() % 3 != 0)
    throw Error("nearest neighbours: queries must be x, y, z triples, got " + std::to_string(queries.size()) +
                " values");
  const int n = static_cast<int>(queries.size() / 3);
  NearestResult r;
  r.index.resize(static_cast<std::size_t>(n));
  r.distance.resize(static_cast<std::size_t>(n));
  const KdTree& index = tree_->index;
  parallel_chunks(n, threads, [&](int, int begin, int end) {
    for (int q = begin; q < end; ++q) {
      const std::size_t i = static_cast<std::size_t>(q);
      double squared = 0;
      index.knnSearch(&queries[3 * i], 1, &r.index[i], &squared);
      r.distance[i] = std::sqrt(squared);
    }
  });
  return r;
}

}  // namespace rayonet
