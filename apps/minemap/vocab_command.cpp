// minemap vocab: a fixed bag-of-words vocabulary for SLAM's relocalization and loop closing.

#include <spdlog/spdlog.h>

#include <chrono>
#include <memory>

#include "commands.hpp"
#include "minemap/slam/map_file.hpp"
#include "minemap/slam/vocabulary_training.hpp"

namespace minemap::app {

namespace {

struct VocabOptions {
  std::vector<std::string> images;
  std::string out;
  std::size_t every = 1;
  int features = 1000;
  int branching = 10;
  int depth = 4;
};

void train(const VocabOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  std::vector<std::filesystem::path> folders(o.images.begin(), o.images.end());
  const std::vector<std::filesystem::path> images = slam::training_images(folders, o.every);
  slam::VocabularyTrainingConfig config;
  config.orb.features = o.features;
  config.vocabulary.branching = o.branching;
  config.vocabulary.depth = o.depth;
  const slam::VocabularyTrainingResult result = slam::train_vocabulary_on_images(images, config);
  slam::write_vocabulary_file(o.out, result.vocabulary);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  spdlog::info("vocab: {} words from {} descriptors of {} images in {:.1f} s -> {}",
               result.vocabulary.tree.words, result.descriptors, result.images, s, o.out);
}

}  // namespace

void add_vocab_command(CLI::App& root, Action& action) {
  CLI::App* vocab =
      root.add_subcommand("vocab", "Bag-of-words vocabularies for relocalization and loop closing");
  vocab->require_subcommand(1);
  auto o = std::make_shared<VocabOptions>();
  CLI::App* cmd = vocab->add_subcommand(
      "train", "Train a vocabulary tree on the ORB descriptors of images (each image a document)");
  cmd->add_option("--images", o->images, "Folders of .png/.jpg images (searched recursively)")
      ->required();
  cmd->add_option("--out", o->out, "Vocabulary file to write (.mmvoc)")->required();
  cmd->add_option("--every", o->every, "Every n-th image of each folder")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--features", o->features, "ORB features per image")
      ->capture_default_str()
      ->check(CLI::Range(100, 20000));
  cmd->add_option("--branching", o->branching, "Children per node")
      ->capture_default_str()
      ->check(CLI::Range(2, 32));
  cmd->add_option("--depth", o->depth, "Levels (up to branching^depth words)")
      ->capture_default_str()
      ->check(CLI::Range(1, 6));
  cmd->callback([o, &action] { action = [o] { train(*o); }; });
}

}  // namespace minemap::app
