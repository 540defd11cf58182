#include "minemap/slam/vocabulary_training.hpp"

#include <algorithm>
#include <opencv2/imgcodecs.hpp>

#include "minemap/core/error.hpp"

namespace minemap::slam {

namespace fs = std::filesystem;

std::vector<fs::path> training_images(const std::vector<fs::path>& folders, std::size_t every) {
  std::vector<fs::path> out;
  for (const fs::path& folder : folders) {
    if (!fs::is_directory(folder)) throw InputError(folder.string() + ": no such folder");
    std::vector<fs::path> found;
    for (const auto& entry : fs::recursive_directory_iterator(folder)) {
      std::string ext = entry.path().extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(),
                     [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
      if (entry.is_regular_file() && (ext == ".png" || ext == ".jpg" || ext == ".jpeg")) {
        found.push_back(entry.path());
      }
    }
    if (found.empty()) throw InputError(folder.string() + ": no .png or .jpg image in it");
    std::sort(found.begin(), found.end());
    for (std::size_t i = 0; i < found.size(); i += std::max<std::size_t>(1, every)) {
      out.push_back(found[i]);
    }
  }
  return out;
}

VocabularyTrainingResult train_vocabulary_on_images(const std::vector<fs::path>& images,
                                                    const VocabularyTrainingConfig& config) {
  if (images.empty()) throw InputError("vocabulary training: no images");
  const OrbExtractor extractor(config.orb);
  std::vector<std::vector<Descriptor>> documents;
  VocabularyTrainingResult result;
  for (const fs::path& image : images) {
    const cv::Mat gray = cv::imread(image.string(), cv::IMREAD_GRAYSCALE);
    if (gray.empty()) throw InputError(image.string() + ": not a readable image");
    OrbFeatures features = extractor.extract(gray);
    if (features.descriptors.empty()) continue;
    result.descriptors += features.descriptors.size();
    documents.push_back(std::move(features.descriptors));
  }
  if (documents.empty()) throw InputError("vocabulary training: no ORB feature in any image");
  result.images = documents.size();
  result.vocabulary = train_vocabulary(documents, config.vocabulary);
  return result;
}

}  // namespace minemap::slam
