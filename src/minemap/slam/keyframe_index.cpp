#include "minemap/slam/keyframe_index.hpp"

#include <algorithm>
#include <cmath>

namespace minemap::slam {

KeyframeIndex::KeyframeIndex(KeyframeIndexConfig config) : config_(std::move(config)) {
  if (config_.fixed) {
    restore({config_.fixed->tree, config_.fixed->idf, {}});
  }
}

TrainedVocabulary train_vocabulary(const std::vector<std::vector<Descriptor>>& images,
                                   const VocabularyConfig& config) {
  KeyframeIndexConfig index_config;
  index_config.vocabulary = config;
  KeyframeIndex index(index_config);
  std::vector<std::pair<KeyFrameId, const std::vector<Descriptor>*>> documents;
  for (std::size_t i = 0; i < images.size(); ++i) {
    documents.push_back({static_cast<KeyFrameId>(i), &images[i]});
  }
  index.train(documents);
  KeyframeIndex::State state = index.state();
  return {std::move(state.vocabulary), std::move(state.idf)};
}

void KeyframeIndex::train(
    const std::vector<std::pair<KeyFrameId, const std::vector<Descriptor>*>>& keyframes) {
  std::vector<Descriptor> all;
  for (const auto& [id, descriptors] : keyframes) {
    all.insert(all.end(), descriptors->begin(), descriptors->end());
  }
  vocabulary_ = Vocabulary::train(all, config_.vocabulary);
  // IDF: log(N / n_w) over the training keyframes; words none of them has get log(N).
  std::vector<int> documents(static_cast<std::size_t>(vocabulary_.size()), 0);
  for (const auto& [id, descriptors] : keyframes) {
    std::vector<int> words;
    for (const Descriptor& d : *descriptors) words.push_back(vocabulary_.word(d));
    std::sort(words.begin(), words.end());
    words.erase(std::unique(words.begin(), words.end()), words.end());
    for (int w : words) ++documents[static_cast<std::size_t>(w)];
  }
  const auto n = static_cast<double>(keyframes.size());
  idf_.resize(documents.size());
  for (std::size_t w = 0; w < documents.size(); ++w) {
    idf_[w] = std::log(n / std::max(1, documents[w]));
  }
  vectors_.clear();
  inverted_.assign(documents.size(), {});
  for (const auto& [id, descriptors] : keyframes) add(id, *descriptors);
}

void KeyframeIndex::restore(State state) {
  vocabulary_ = Vocabulary::from_state(std::move(state.vocabulary));
  idf_ = std::move(state.idf);
  vectors_ = std::move(state.vectors);
  // Postings in keyframe order, as add() makes them when keyframes arrive in id order.
  inverted_.assign(static_cast<std::size_t>(vocabulary_.size()), {});
  for (const auto& [keyframe, vector] : vectors_) {
    for (const auto& [w, v] : vector)
      inverted_[static_cast<std::size_t>(w)].push_back({keyframe, v});
  }
}

BowVector KeyframeIndex::transform(const std::vector<Descriptor>& descriptors) const {
  std::map<int, double> weights;
  for (const Descriptor& d : descriptors) {
    const int w = vocabulary_.word(d);
    weights[w] += idf_[static_cast<std::size_t>(w)];  // TF-IDF up to the 1/n of TF
  }
  double sum = 0.0;
  for (const auto& [w, v] : weights) sum += v;
  BowVector vector;
  for (const auto& [w, v] : weights) {
    if (v > 0.0) vector.push_back({w, v / sum});
  }
  return vector;
}

void KeyframeIndex::add(KeyFrameId keyframe, const std::vector<Descriptor>& descriptors) {
  if (!trained() || vectors_.contains(keyframe)) return;
  BowVector vector = transform(descriptors);
  for (const auto& [w, v] : vector) inverted_[static_cast<std::size_t>(w)].push_back({keyframe, v});
  vectors_.emplace(keyframe, std::move(vector));
}

void KeyframeIndex::erase(KeyFrameId keyframe) {
  const auto it = vectors_.find(keyframe);
  if (it == vectors_.end()) return;
  for (const auto& [w, v] : it->second) {
    auto& postings = inverted_[static_cast<std::size_t>(w)];
    std::erase_if(postings, [&](const auto& entry) { return entry.first == keyframe; });
  }
  vectors_.erase(it);
}

void KeyframeIndex::update(const MapStore& map) {
  if (!trained()) {
    if (map.keyframes().size() < config_.train_after_keyframes) return;
    std::vector<std::pair<KeyFrameId, const std::vector<Descriptor>*>> training;
    for (const auto& [id, kf] : map.keyframes()) training.push_back({id, &kf.frame.descriptors});
    train(training);
    return;
  }
  std::vector<KeyFrameId> erased;
  for (const auto& [id, vector] : vectors_) {
    if (!map.has_keyframe(id)) erased.push_back(id);
  }
  for (KeyFrameId id : erased) erase(id);
  for (const auto& [id, kf] : map.keyframes()) {
    if (!vectors_.contains(id)) add(id, kf.frame.descriptors);
  }
}

std::vector<IndexMatch> KeyframeIndex::scores(const BowVector& vector) const {
  if (!trained()) return {};
  // For L1-normalised a, b: |a - b|_1 = 2 - sum over shared words of (|a| + |b| - |a - b|).
  std::map<KeyFrameId, double> shared;
  for (const auto& [w, a] : vector) {
    for (const auto& [keyframe, b] : inverted_[static_cast<std::size_t>(w)]) {
      shared[keyframe] += a + b - std::abs(a - b);
    }
  }
  std::vector<IndexMatch> matches;
  matches.reserve(shared.size());
  for (const auto& [keyframe, sum] : shared) matches.push_back({keyframe, 0.5 * sum});
  return matches;
}

std::vector<IndexMatch> KeyframeIndex::query(const std::vector<Descriptor>& descriptors,
                                             std::size_t max_results) const {
  if (!trained() || max_results == 0) return {};
  std::vector<IndexMatch> matches = scores(transform(descriptors));
  const std::size_t n = std::min(max_results, matches.size());
  std::partial_sort(matches.begin(), matches.begin() + static_cast<long>(n), matches.end(),
                    [](const IndexMatch& x, const IndexMatch& y) {
                      return x.score > y.score || (x.score == y.score && x.keyframe < y.keyframe);
                    });
  matches.resize(n);
  return matches;
}

double bow_score(const BowVector& a, const BowVector& b) {
  double sum = 0.0;
  auto i = a.begin();
  auto j = b.begin();
  while (i != a.end() && j != b.end()) {
    if (i->first < j->first) {
      ++i;
    } else if (j->first < i->first) {
      ++j;
    } else {
      sum += i->second + j->second - std::abs(i->second - j->second);
      ++i;
      ++j;
    }
  }
  return 0.5 * sum;
}

}  // namespace minemap::slam
