#include "minemap/cloud/nearest_neighbors.hpp"

#include <cmath>
#include <limits>
#include <nanoflann.hpp>

namespace minemap::cloud {

struct NearestNeighbors::Index {
  struct Adaptor {
    std::vector<Eigen::Vector3f> points;
    [[nodiscard]] std::size_t kdtree_get_point_count() const { return points.size(); }
    [[nodiscard]] float kdtree_get_pt(std::size_t i, std::size_t dim) const {
      return points[i][static_cast<int>(dim)];
    }
    template <class Box>
    bool kdtree_get_bbox(Box&) const {
      return false;
    }
  };
  using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, Adaptor>,
                                                   Adaptor, 3, std::uint32_t>;
  Adaptor adaptor;
  Tree tree;
  explicit Index(std::vector<Eigen::Vector3f> points)
      : adaptor{std::move(points)},
        tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16)) {}
};

NearestNeighbors::NearestNeighbors(std::vector<Eigen::Vector3f> points)
    : index_(std::make_unique<Index>(std::move(points))) {}
NearestNeighbors::~NearestNeighbors() = default;
NearestNeighbors::NearestNeighbors(NearestNeighbors&&) noexcept = default;
NearestNeighbors& NearestNeighbors::operator=(NearestNeighbors&&) noexcept = default;

std::size_t NearestNeighbors::size() const { return index_->adaptor.points.size(); }

std::vector<NearestNeighbors::Neighbor> NearestNeighbors::nearest(const Eigen::Vector3f& query,
                                                                  std::size_t k) const {
  k = std::min(k, size());
  std::vector<std::uint32_t> indices(k);
  std::vector<float> squared(k);
  const std::size_t found = index_->tree.knnSearch(query.data(), k, indices.data(), squared.data());
  std::vector<Neighbor> result(found);
  for (std::size_t i = 0; i < found; ++i) result[i] = {indices[i], std::sqrt(squared[i])};
  return result;
}

float NearestNeighbors::nearest_distance(const Eigen::Vector3f& query) const {
  if (size() == 0) return std::numeric_limits<float>::infinity();
  std::uint32_t index = 0;
  float squared = 0.0f;
  index_->tree.knnSearch(query.data(), 1, &index, &squared);
  return std::sqrt(squared);
}

}  // namespace minemap::cloud
