// The fixed vocabulary: trained on descriptors, written and read back to the bit, used by the
// keyframe index from its first keyframe; a corrupt, truncated or foreign file is refused with
// one line naming it.

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "minemap/core/error.hpp"
#include "minemap/io/binary_buffer.hpp"
#include "minemap/slam/map_file.hpp"

namespace minemap::slam {
namespace {

namespace fs = std::filesystem;

// Descriptors around a few random centres, so that the tree has structure to find.
std::vector<std::vector<Descriptor>> documents(int images, int per_image) {
  std::mt19937_64 rng(5);
  std::vector<Descriptor> centres(40);
  for (Descriptor& c : centres) {
    for (auto& byte : c) byte = static_cast<std::uint8_t>(rng());
  }
  std::vector<std::vector<Descriptor>> out(static_cast<std::size_t>(images));
  for (auto& image : out) {
    for (int i = 0; i < per_image; ++i) {
      Descriptor d = centres[rng() % centres.size()];
      for (int flip = 0; flip < 6; ++flip) d[rng() % d.size()] ^= 1u << (rng() % 8);
      image.push_back(d);
    }
  }
  return out;
}

fs::path temp(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / "minemap-tests" /
                       ("VocabularyFile-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir / name;
}

void write_bytes(const fs::path& file, const std::vector<unsigned char>& bytes) {
  std::ofstream out(file, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
}

void expect_refused(const fs::path& file, const std::string& what) {
  try {
    (void)read_vocabulary_file(file);
    ADD_FAILURE() << "read " << file;
  } catch (const InputError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(file.string()), std::string::npos) << message;
    EXPECT_NE(message.find(what), std::string::npos) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  }
}

VocabularyConfig small() {
  VocabularyConfig config;
  config.branching = 4;
  config.depth = 3;
  return config;
}

TEST(VocabularyFile, RoundTripsToTheBit) {
  const TrainedVocabulary trained = train_vocabulary(documents(12, 80), small());
  ASSERT_GT(trained.tree.words, 10);
  ASSERT_EQ(trained.idf.size(), static_cast<std::size_t>(trained.tree.words));
  const fs::path file = temp("round.mmvoc");
  write_vocabulary_file(file, trained);
  const TrainedVocabulary back = read_vocabulary_file(file);
  EXPECT_EQ(encode_vocabulary(back), encode_vocabulary(trained));
  EXPECT_EQ(back.idf, trained.idf);
}

TEST(VocabularyFile, TheIndexUsesItFromTheFirstKeyframe) {
  const auto docs = documents(12, 80);
  KeyframeIndexConfig config;
  config.fixed = std::make_shared<const TrainedVocabulary>(train_vocabulary(docs, small()));
  KeyframeIndex index(config);
  EXPECT_TRUE(index.trained());
  index.add(0, docs[3]);
  index.add(1, docs[7]);
  const std::vector<IndexMatch> best = index.query(docs[7], 1);
  ASSERT_EQ(best.size(), 1u);
  EXPECT_EQ(best.front().keyframe, 1);
  EXPECT_NEAR(best.front().score, 1.0, 1e-12);
}

TEST(VocabularyFile, BadFilesAreRefusedNamingTheFile) {
  const TrainedVocabulary trained = train_vocabulary(documents(6, 60), small());
  const std::vector<unsigned char> good = encode_vocabulary(trained);
  std::vector<unsigned char> bytes = good;
  bytes[bytes.size() / 2] ^= 0x10;
  write_bytes(temp("flipped.mmvoc"), bytes);
  expect_refused(temp("flipped.mmvoc"), "checksum mismatch");
  bytes.assign(good.begin(), good.begin() + static_cast<long>(good.size() / 3));
  write_bytes(temp("short.mmvoc"), bytes);
  expect_refused(temp("short.mmvoc"), "truncated");
  bytes = good;
  bytes[0] = 'X';
  write_bytes(temp("magic.mmvoc"), bytes);
  expect_refused(temp("magic.mmvoc"), "not a minemap vocabulary");
  bytes = good;
  bytes[8] = 9;  // the version
  write_bytes(temp("version.mmvoc"), bytes);
  expect_refused(temp("version.mmvoc"), "vocabulary format version 9");
  // Each kind of file refuses the other.
  write_bytes(temp("vocabulary.slam"), good);
  EXPECT_THROW((void)read_slam_file(temp("vocabulary.slam")), InputError);
  expect_refused(temp("missing.mmvoc"), "missing.mmvoc");
  fs::remove_all(temp("").parent_path());
}

}  // namespace
}  // namespace minemap::slam
