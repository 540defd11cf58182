#include "minemap/slam/vocabulary.hpp"

#include <algorithm>
#include <array>

#include "minemap/core/error.hpp"

namespace minemap::slam {

namespace {

// splitmix64: a small deterministic generator, identical on every platform.
std::uint64_t next_random(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// Bitwise majority of the members: each bit set when more than half of them have it.
Descriptor majority(const std::vector<int>& members, const std::vector<Descriptor>& descriptors) {
  std::array<int, 256> ones{};
  for (int m : members) {
    const Descriptor& d = descriptors[static_cast<std::size_t>(m)];
    for (std::size_t w = 0; w < 4; ++w) {
      for (std::uint64_t bits = d[w]; bits != 0; bits &= bits - 1) {
        ++ones[w * 64 + static_cast<std::size_t>(std::countr_zero(bits))];
      }
    }
  }
  Descriptor centre{};
  const auto half = static_cast<int>(members.size());
  for (std::size_t b = 0; b < 256; ++b) {
    if (2 * ones[b] > half) centre[b / 64] |= std::uint64_t{1} << (b % 64);
  }
  return centre;
}

// k-means++ seeding with Hamming distance: each next centre drawn with probability
// proportional to the squared distance to the nearest centre so far.
std::vector<Descriptor> seed_centres(const std::vector<int>& members,
                                     const std::vector<Descriptor>& descriptors, int k,
                                     std::uint64_t& rng) {
  std::vector<Descriptor> centres;
  const auto of = [&](std::size_t i) -> const Descriptor& {
    return descriptors[static_cast<std::size_t>(members[i])];
  };
  centres.push_back(of(next_random(rng) % members.size()));
  std::vector<std::uint64_t> nearest(members.size());
  for (std::size_t i = 0; i < members.size(); ++i) {
    const auto d = static_cast<std::uint64_t>(hamming_distance(of(i), centres[0]));
    nearest[i] = d * d;
  }
  while (static_cast<int>(centres.size()) < k) {
    std::uint64_t total = 0;
    for (std::uint64_t d : nearest) total += d;
    if (total == 0) break;  // every member equals a centre
    std::uint64_t pick = next_random(rng) % total;
    std::size_t chosen = 0;
    while (pick >= nearest[chosen]) pick -= nearest[chosen++];
    centres.push_back(of(chosen));
    for (std::size_t i = 0; i < members.size(); ++i) {
      const auto d = static_cast<std::uint64_t>(hamming_distance(of(i), centres.back()));
      nearest[i] = std::min(nearest[i], d * d);
    }
  }
  return centres;
}

int nearest_centre(const Descriptor& d, const std::vector<Descriptor>& centres) {
  int best = 0, best_distance = 257;
  for (std::size_t c = 0; c < centres.size(); ++c) {
    const int distance = hamming_distance(d, centres[c]);
    if (distance < best_distance) {
      best_distance = distance;
      best = static_cast<int>(c);
    }
  }
  return best;
}

}  // namespace

Vocabulary Vocabulary::train(const std::vector<Descriptor>& descriptors, VocabularyConfig config) {
  if (descriptors.empty()) throw InputError("vocabulary: no descriptors to train on");
  if (config.branching < 2 || config.depth < 1) {
    throw InputError("vocabulary: branching " + std::to_string(config.branching) + " and depth " +
                     std::to_string(config.depth) + " (need >= 2 and >= 1)");
  }
  Vocabulary vocabulary;
  vocabulary.nodes_.push_back({majority({0}, descriptors), {}, -1});
  std::vector<int> all(descriptors.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  std::uint64_t rng = config.seed;
  vocabulary.build(0, std::move(all), descriptors, 0, config, rng);
  return vocabulary;
}

void Vocabulary::build(int node, std::vector<int> members,
                       const std::vector<Descriptor>& descriptors, int level,
                       const VocabularyConfig& config, std::uint64_t& rng) {
  if (level == config.depth || static_cast<int>(members.size()) <= config.branching) {
    nodes_[static_cast<std::size_t>(node)].word = words_++;
    return;
  }
  std::vector<Descriptor> centres = seed_centres(members, descriptors, config.branching, rng);
  std::vector<int> assignment(members.size(), -1);
  std::vector<std::vector<int>> clusters;
  for (int round = 0; round < config.iterations; ++round) {
    bool changed = false;
    for (std::size_t i = 0; i < members.size(); ++i) {
      const int c = nearest_centre(descriptors[static_cast<std::size_t>(members[i])], centres);
      changed = changed || c != assignment[i];
      assignment[i] = c;
    }
    clusters.assign(centres.size(), {});
    for (std::size_t i = 0; i < members.size(); ++i) {
      clusters[static_cast<std::size_t>(assignment[i])].push_back(members[i]);
    }
    if (!changed) break;
    for (std::size_t c = 0; c < centres.size(); ++c) {
      if (!clusters[c].empty()) centres[c] = majority(clusters[c], descriptors);
    }
  }
  if (std::count_if(clusters.begin(), clusters.end(),
                    [](const std::vector<int>& c) { return !c.empty(); }) < 2) {
    nodes_[static_cast<std::size_t>(node)].word = words_++;  // cannot be split further
    return;
  }
  for (std::size_t c = 0; c < centres.size(); ++c) {
    if (clusters[c].empty()) continue;
    const int child = static_cast<int>(nodes_.size());
    nodes_.push_back({centres[c], {}, -1});
    nodes_[static_cast<std::size_t>(node)].children.push_back(child);
    build(child, std::move(clusters[c]), descriptors, level + 1, config, rng);
  }
}

Vocabulary Vocabulary::from_state(State state) {
  Vocabulary vocabulary;
  vocabulary.nodes_ = std::move(state.nodes);
  vocabulary.words_ = state.words;
  return vocabulary;
}

int Vocabulary::word(const Descriptor& descriptor) const {
  std::size_t node = 0;
  while (!nodes_[node].children.empty()) {
    std::size_t best = 0;
    int best_distance = 257;
    for (int child : nodes_[node].children) {
      const int d = hamming_distance(descriptor, nodes_[static_cast<std::size_t>(child)].centre);
      if (d < best_distance) {
        best_distance = d;
        best = static_cast<std::size_t>(child);
      }
    }
    node = best;
  }
  return nodes_[node].word;
}

}  // namespace minemap::slam
