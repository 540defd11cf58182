#pragma once
// Training a fixed vocabulary offline (`minemap vocab train`): ORB descriptors of many images,
// each image one document for the IDF, clustered into the vocabulary tree (vocabulary.hpp).

#include <filesystem>
#include <vector>

#include "minemap/slam/keyframe_index.hpp"
#include "minemap/slam/orb_extractor.hpp"

namespace minemap::slam {

struct VocabularyTrainingConfig {
  OrbConfig orb;
  VocabularyConfig vocabulary;
  std::size_t every = 1;  // every n-th image of each folder, in name order
};

struct VocabularyTrainingResult {
  TrainedVocabulary vocabulary;
  std::size_t images = 0;
  std::size_t descriptors = 0;
};

// The .png and .jpg files under each folder (recursively), in name order, every n-th of each
// folder. Throws InputError naming a folder that does not exist or holds no image.
[[nodiscard]] std::vector<std::filesystem::path> training_images(
    const std::vector<std::filesystem::path>& folders, std::size_t every);

// Reads each image as grey (InputError naming an unreadable one), extracts ORB, trains.
[[nodiscard]] VocabularyTrainingResult train_vocabulary_on_images(
    const std::vector<std::filesystem::path>& images, const VocabularyTrainingConfig& config);

}  // namespace minemap::slam
