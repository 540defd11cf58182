#pragma once
// A bag-of-words index over the keyframes, for relocalization candidates now and loop
// closing later. No offline vocabulary exists, so the index trains its own (Vocabulary)
// from the descriptors of the first keyframes, once the map has enough of them, and then
// indexes every keyframe. Keyframe vectors are TF-IDF weighted (IDF from the training
// keyframes) and L1-normalised; inverted files give the L1 score of DBoW2,
// s(a, b) = 1 - |a - b|_1 / 2, summed only over the words the two share.

#include <cstddef>
#include <map>
#include <memory>
#include <utility>
#include <vector>

#include "minemap/slam/map_store.hpp"
#include "minemap/slam/vocabulary.hpp"

namespace minemap::slam {

// A vocabulary trained offline, with the IDF of its training images (`minemap vocab train`,
// map_file.hpp's vocabulary file).
struct TrainedVocabulary {
  Vocabulary::State tree;
  std::vector<double> idf;  // per word
};

struct KeyframeIndexConfig {
  VocabularyConfig vocabulary;
  std::size_t train_after_keyframes = 20;  // until then callers fall back to brute force
  // Given: every keyframe is indexed with it from the first on, and nothing is trained.
  std::shared_ptr<const TrainedVocabulary> fixed;
};

// Trains a vocabulary on images' descriptors (each image one document for the IDF).
[[nodiscard]] TrainedVocabulary train_vocabulary(const std::vector<std::vector<Descriptor>>& images,
                                                 const VocabularyConfig& config);

using BowVector = std::vector<std::pair<int, double>>;  // (word, weight), by word, sum 1

struct IndexMatch {
  KeyFrameId keyframe = kNoId;
  double score = 0.0;  // in [0, 1], 1 for identical vectors
};

class KeyframeIndex {
 public:
  explicit KeyframeIndex(KeyframeIndexConfig config = {});

  // What the index holds, for saving and restoring it (slam/map_file.hpp); the inverted
  // files follow from the vectors and are rebuilt by restore(). Untrained: all empty.
  struct State {
    Vocabulary::State vocabulary;
    std::vector<double> idf;  // per word
    std::map<KeyFrameId, BowVector> vectors;
  };
  [[nodiscard]] State state() const { return {vocabulary_.state(), idf_, vectors_}; }
  // The caller has checked the state (map_file.cpp does): one idf per word, vectors by
  // word, their words in the vocabulary.
  void restore(State state);

  // Brings the index in line with the map: trains the vocabulary once the map holds
  // train_after_keyframes keyframes, then adds new keyframes and drops erased ones.
  void update(const MapStore& map);
  // Trains on the given keyframes' descriptors (each one a document for the IDF) and
  // indexes them; for tests and callers with their own training set.
  void train(const std::vector<std::pair<KeyFrameId, const std::vector<Descriptor>*>>& keyframes);
  void add(KeyFrameId keyframe, const std::vector<Descriptor>& descriptors);
  void erase(KeyFrameId keyframe);

  [[nodiscard]] bool trained() const { return !vocabulary_.empty(); }
  [[nodiscard]] std::size_t size() const { return vectors_.size(); }
  [[nodiscard]] const Vocabulary& vocabulary() const { return vocabulary_; }
  [[nodiscard]] BowVector transform(const std::vector<Descriptor>& descriptors) const;
  // The best max_results keyframes by score (ties by id), scores > 0 only. Empty when
  // the index is not trained.
  [[nodiscard]] std::vector<IndexMatch> query(const std::vector<Descriptor>& descriptors,
                                              std::size_t max_results) const;
  [[nodiscard]] std::vector<IndexMatch> query(const Frame& frame, std::size_t max_results) const {
    return query(frame.descriptors, max_results);
  }
  // Every indexed keyframe sharing a word with the vector, with its score, by id.
  [[nodiscard]] std::vector<IndexMatch> scores(const BowVector& vector) const;
  // An indexed keyframe's vector; null when it is not indexed.
  [[nodiscard]] const BowVector* vector_of(KeyFrameId keyframe) const {
    const auto it = vectors_.find(keyframe);
    return it == vectors_.end() ? nullptr : &it->second;
  }

 private:
  KeyframeIndexConfig config_;
  Vocabulary vocabulary_;
  std::vector<double> idf_;                                           // per word
  std::map<KeyFrameId, BowVector> vectors_;                           // indexed keyframes
  std::vector<std::vector<std::pair<KeyFrameId, double>>> inverted_;  // per word
};

// L1 score between two L1-normalised vectors.
[[nodiscard]] double bow_score(const BowVector& a, const BowVector& b);

}  // namespace minemap::slam
