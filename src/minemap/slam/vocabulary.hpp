#pragma once
// A vocabulary of binary words for ORB descriptors, built on the fly: hierarchical
// k-majority clustering (k-means with Hamming distance and bitwise-majority centres, as
// DBoW2 trains its trees), `branching` children per node and `depth` levels. A descriptor's
// word is the leaf reached by descending to the nearest child at every level.

#include <cstdint>
#include <vector>

#include "minemap/slam/orb_extractor.hpp"

namespace minemap::slam {

struct VocabularyConfig {
  int branching = 10;
  int depth = 4;       // up to branching^depth words
  int iterations = 6;  // k-majority rounds per node (stops early when stable)
  std::uint64_t seed = 7;
};

class Vocabulary {
 public:
  struct Node {
    Descriptor centre{};
    std::vector<int> children;  // node indices; empty for a leaf
    int word = -1;              // leaves only
  };
  // The tree as it is, for saving and restoring it (slam/map_file.hpp). nodes[0] is the root;
  // a node's children come after it.
  struct State {
    std::vector<Node> nodes;
    int words = 0;
  };

  Vocabulary() = default;
  // The caller has checked the state (map_file.cpp does): children after their parent,
  // a word in [0, words) at every leaf.
  static Vocabulary from_state(State state);
  [[nodiscard]] State state() const { return {nodes_, words_}; }
  // Throws InputError for an empty training set or a config with branching < 2 or depth < 1.
  static Vocabulary train(const std::vector<Descriptor>& descriptors, VocabularyConfig config = {});

  [[nodiscard]] bool empty() const { return words_ == 0; }
  [[nodiscard]] int size() const { return words_; }
  // The word of a descriptor, in [0, size()); the vocabulary must not be empty.
  [[nodiscard]] int word(const Descriptor& descriptor) const;

 private:
  void build(int node, std::vector<int> members, const std::vector<Descriptor>& descriptors,
             int level, const VocabularyConfig& config, std::uint64_t& rng);

  std::vector<Node> nodes_;  // nodes_[0] is the root
  int words_ = 0;
};

}  // namespace minemap::slam
