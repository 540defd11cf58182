#pragma once
// k-nearest-neighbour queries over a fixed point set (a k-d tree from nanoflann).

#include <Eigen/Core>
#include <memory>
#include <vector>

namespace minemap::cloud {

class NearestNeighbors {
 public:
  // Keeps a copy of the points.
  explicit NearestNeighbors(std::vector<Eigen::Vector3f> points);
  ~NearestNeighbors();
  NearestNeighbors(NearestNeighbors&&) noexcept;
  NearestNeighbors& operator=(NearestNeighbors&&) noexcept;

  struct Neighbor {
    std::uint32_t index;
    float distance_m;
  };
  // Up to k neighbours, nearest first. Thread-safe for concurrent queries.
  [[nodiscard]] std::vector<Neighbor> nearest(const Eigen::Vector3f& query, std::size_t k) const;
  // Distance to the nearest point (infinity when the set is empty).
  [[nodiscard]] float nearest_distance(const Eigen::Vector3f& query) const;
  [[nodiscard]] std::size_t size() const;

 private:
  struct Index;
  std::unique_ptr<Index> index_;
};

}  // namespace minemap::cloud
