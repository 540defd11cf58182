#include <gtest/gtest.h>

#include <random>

#include "minemap/core/error.hpp"
#include "minemap/io/lzf.hpp"
#include "minemap/io/pcd.hpp"
#include "minemap/io/ply.hpp"
#include "support/test_data.hpp"
#include "test_files.hpp"

namespace minemap::io {
namespace {

using test::expect_input_error;

PointCloud random_cloud(std::size_t n, bool colors, bool normals) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-10.0f, 10.0f);
  std::uniform_int_distribution<int> c(0, 255);
  PointCloud cloud;
  for (std::size_t i = 0; i < n; ++i) {
    cloud.points.emplace_back(u(rng), u(rng), u(rng));
    if (colors)
      cloud.colors.push_back({static_cast<std::uint8_t>(c(rng)), static_cast<std::uint8_t>(c(rng)),
                              static_cast<std::uint8_t>(c(rng))});
    if (normals) cloud.normals.push_back(Eigen::Vector3f(u(rng), u(rng), u(rng)).normalized());
  }
  return cloud;
}

void expect_same(const PointCloud& a, const PointCloud& b) {
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a.has_colors(), b.has_colors());
  ASSERT_EQ(a.has_normals(), b.has_normals());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a.points[i], b.points[i]) << i;
    if (a.has_colors()) {
      ASSERT_EQ(a.colors[i], b.colors[i]) << i;
    }
    if (a.has_normals()) {
      ASSERT_EQ(a.normals[i], b.normals[i]) << i;
    }
  }
}

struct Variant {
  bool colors, normals;
};

class PointCloudRoundTrip : public ::testing::TestWithParam<Variant> {};

TEST_P(PointCloudRoundTrip, PlyAndPcdInEveryEncoding) {
  const auto dir = test::scratch_dir();
  const PointCloud cloud = random_cloud(1000, GetParam().colors, GetParam().normals);
  write_ply(dir / "b.ply", cloud, PlyFormat::kBinaryLittleEndian);
  expect_same(read_ply(dir / "b.ply"), cloud);
  write_ply(dir / "a.ply", cloud, PlyFormat::kAscii);
  expect_same(read_ply(dir / "a.ply"), cloud);
  for (PcdFormat f : {PcdFormat::kAscii, PcdFormat::kBinary, PcdFormat::kBinaryCompressed}) {
    write_pcd(dir / "c.pcd", cloud, f);
    expect_same(read_pcd(dir / "c.pcd"), cloud);
  }
}

INSTANTIATE_TEST_SUITE_P(Attributes, PointCloudRoundTrip,
                         ::testing::Values(Variant{false, false}, Variant{true, false},
                                           Variant{true, true}, Variant{false, true}));

TEST(Ply, SkipsOtherElementsAndProperties) {
  const auto dir = test::scratch_dir();
  test::write_file(
      dir / "mesh.ply",
      "ply\nformat ascii 1.0\ncomment x\nelement vertex 3\nproperty double x\nproperty double y\n"
      "property double z\nproperty float intensity\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n0 0 0 5\n1 0 0 5\n0 1 0 5\n3 0 1 2\n");
  const PointCloud cloud = read_ply(dir / "mesh.ply");
  ASSERT_EQ(cloud.size(), 3u);
  EXPECT_EQ(cloud.points[1], Eigen::Vector3f(1, 0, 0));
  EXPECT_FALSE(cloud.has_colors());
}

TEST(Ply, TruncatedAndCorruptFilesFailClearly) {
  const auto dir = test::scratch_dir();
  write_ply(dir / "t.ply", random_cloud(100, true, false));
  std::filesystem::resize_file(dir / "t.ply", std::filesystem::file_size(dir / "t.ply") - 10);
  expect_input_error([&] { (void)read_ply(dir / "t.ply"); }, {"t.ply", "truncated"});
  test::write_file(dir / "junk.ply", "not a ply at all");
  expect_input_error([&] { (void)read_ply(dir / "junk.ply"); }, {"junk.ply", "not a PLY"});
  test::write_file(dir / "be.ply",
                   "ply\nformat binary_big_endian 1.0\nelement vertex 0\nend_header\n");
  expect_input_error([&] { (void)read_ply(dir / "be.ply"); }, {"be.ply:2", "binary_big_endian"});
  test::write_file(dir / "noxyz.ply",
                   "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n");
  expect_input_error([&] { (void)read_ply(dir / "noxyz.ply"); }, {"lacks x, y or z"});
}

TEST(Pcd, TruncatedAndCorruptFilesFailClearly) {
  const auto dir = test::scratch_dir();
  write_pcd(dir / "b.pcd", random_cloud(100, false, false), PcdFormat::kBinary);
  std::filesystem::resize_file(dir / "b.pcd", std::filesystem::file_size(dir / "b.pcd") - 4);
  expect_input_error([&] { (void)read_pcd(dir / "b.pcd"); }, {"b.pcd", "truncated"});
  write_pcd(dir / "c.pcd", random_cloud(100, false, false), PcdFormat::kBinaryCompressed);
  std::filesystem::resize_file(dir / "c.pcd", std::filesystem::file_size(dir / "c.pcd") - 4);
  expect_input_error([&] { (void)read_pcd(dir / "c.pcd"); }, {"c.pcd", "truncated"});
  test::write_file(
      dir / "h.pcd",
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nPOINTS 1\nDATA ascii\n1 2 3\n");
  expect_input_error([&] { (void)read_pcd(dir / "h.pcd"); }, {"h.pcd", "disagree"});
  test::write_file(dir / "a.pcd",
                   "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 2\nDATA ascii\n1 2 3\n");
  expect_input_error([&] { (void)read_pcd(dir / "a.pcd"); }, {"a.pcd", "ends after 1 of 2"});
}

TEST(Pcd, DropsNonFinitePoints) {
  const auto dir = test::scratch_dir();
  test::write_file(
      dir / "n.pcd",
      "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 2\nDATA ascii\nnan nan nan\n1 2 3\n");
  EXPECT_EQ(read_pcd(dir / "n.pcd").size(), 1u);
}

TEST(Pcd, ReadsRealCompressedMineScans) {
  MINEMAP_REQUIRE_DATA(folder, "jinchuan_mine_lidar_pcd");
  const PointCloud scan = read_pcd(folder / "dataset/2025-04-21-11-04-46.pcd");
  EXPECT_EQ(scan.size(), 176758u);
  Eigen::Vector3f low = scan.points[0], high = scan.points[0];
  for (const auto& p : scan.points) {
    low = low.cwiseMin(p);
    high = high.cwiseMax(p);
  }
  // README: extent approx. x -22..108, y -97..15, z -128..4 m.
  EXPECT_NEAR(low.x(), -22, 3);
  EXPECT_NEAR(high.x(), 108, 3);
  EXPECT_NEAR(low.y(), -97, 3);
  EXPECT_NEAR(high.y(), 15, 3);
  EXPECT_EQ(read_pcd(folder / "dataset/2025-05-13-10-25-38.pcd").size(), 239171u);
  EXPECT_EQ(read_pcd(folder / "output/21_all_25_all.pcd").size(), 98802u);
}

TEST(Lzf, RoundTripAndCorruption) {
  std::vector<unsigned char> data;
  for (int i = 0; i < 100000; ++i)
    data.push_back(static_cast<unsigned char>((i * 7) % 13 + (i / 1000)));
  const auto compressed = lzf_compress(data);
  EXPECT_LT(compressed.size(), data.size() / 2);
  EXPECT_EQ(lzf_decompress(compressed, data.size()), data);
  EXPECT_THROW((void)lzf_decompress(compressed, data.size() + 1), InputError);
  std::vector<unsigned char> bad = {0xE0, 0xFF, 0xFF};  // back-reference before the start
  EXPECT_THROW((void)lzf_decompress(bad, 10), InputError);
}

}  // namespace
}  // namespace minemap::io
