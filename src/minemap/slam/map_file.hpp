#pragma once
// The SLAM map file (.slam): everything SlamSystem needs to go on from where it was saved —
// the map store, the keyframe index, the camera it was made with, what tracking and local
// mapping carry between frames and the per-frame reports and anchors of the trajectory.
//
// Layout (docs/slam.md, "Saving and loading a map"): 8 magic bytes "MMSLAM\r\n", the format
// version (u32), the payload size (u64), the payload, and the CRC-32 (IEEE 802.3) of all
// that precedes it (u32). Integers are little-endian and fixed-width, doubles their IEEE-754
// bits, so a file reads back to the bit on any machine.

#include <cstdint>
#include <filesystem>
#include <vector>

#include "minemap/geometry/camera.hpp"
#include "minemap/slam/keyframe_index.hpp"
#include "minemap/slam/local_mapping.hpp"
#include "minemap/slam/map_store.hpp"
#include "minemap/slam/system.hpp"
#include "minemap/slam/tracking.hpp"

namespace minemap::slam {

// Any change to what the payload holds (a new field in one of the States below) is a new
// version: a file of another version is refused, never half-read.
inline constexpr std::uint32_t kSlamFileVersion = 1;

// What the map's pixels and octaves mean: a map is used only with the same camera (its
// intrinsics, distortion and image size) and the same ORB pyramid.
struct SlamSensor {
  PinholeCamera camera;
  int orb_levels = 0;
  double orb_scale_factor = 0.0;
};

// The whole state of a single-threaded SlamSystem between two frames. Frames carry no
// FeatureGrid here: the grid follows from the features and the camera and is rebuilt on load.
struct SlamState {
  SlamSensor sensor;
  MapStore::State map;
  KeyframeIndex::State index;
  Tracker::State tracker;
  LocalMapper::State mapper;
  LoopCloser::State loops;
  std::vector<FrameReport> reports;
  std::vector<SlamSystem::FrameAnchor> anchors;
};

// The file's bytes (header, payload, checksum).
[[nodiscard]] std::vector<unsigned char> encode_slam_state(const SlamState& state);
// Reads the bytes of `file` back. A short, corrupt (checksum), foreign (magic), other-version
// file, or one whose counts or ids are inconsistent, throws InputError "<file>: <what>".
[[nodiscard]] SlamState decode_slam_state(const std::vector<unsigned char>& bytes,
                                          const std::filesystem::path& file);

// Atomically (io::write_atomically).
void write_slam_file(const std::filesystem::path& file, const SlamState& state);
[[nodiscard]] SlamState read_slam_file(const std::filesystem::path& file);

// Throws InputError naming the file when the map was made with another sensor than `run`.
void check_sensor(const SlamSensor& map, const SlamSensor& run, const std::filesystem::path& file);

// A vocabulary file (.mmvoc): a vocabulary tree with the IDF of its training images, in the
// same container with the magic "MMVOCAB\n" (its own version). Trained by `minemap vocab
// train`; `minemap slam --vocabulary FILE` indexes keyframes with it from the first one on.
inline constexpr std::uint32_t kVocabularyFileVersion = 1;
[[nodiscard]] std::vector<unsigned char> encode_vocabulary(const TrainedVocabulary& vocabulary);
[[nodiscard]] TrainedVocabulary decode_vocabulary(const std::vector<unsigned char>& bytes,
                                                  const std::filesystem::path& file);
void write_vocabulary_file(const std::filesystem::path& file, const TrainedVocabulary& vocabulary);
[[nodiscard]] TrainedVocabulary read_vocabulary_file(const std::filesystem::path& file);

// CRC-32 of IEEE 802.3 (reflected polynomial 0xEDB88320, as zlib and PNG use).
[[nodiscard]] std::uint32_t crc32(const unsigned char* data, std::size_t size);

}  // namespace minemap::slam
