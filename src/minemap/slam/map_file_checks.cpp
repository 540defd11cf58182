// The checks of a decoded SLAM state (map_file_codec.hpp): every id it holds resolves, so
// that tracking, local mapping and the index may take the state for granted.

#include <cmath>
#include <string>

#include "minemap/core/error.hpp"
#include "minemap/slam/map_file_codec.hpp"

namespace minemap::slam {

namespace {

// Keypoints farther than this outside the image are corrupt (the grid casts cells to int).
constexpr double kMaxPixel = 1e6;

class StateChecker {
 public:
  StateChecker(const SlamState& state, const std::filesystem::path& file)
      : state_(state), map_(state.map), file_(file) {}

  void check() {
    check_sensor_values();
    for (const auto& [id, kf] : map_.keyframes) check_keyframe(id, kf);
    for (const auto& [id, p] : map_.points) check_point(id, p);
    check_erased();
    check_invariants();
    check_index();
    check_tracker();
    check_loops();
    check_run();
  }

 private:
  [[noreturn]] void fail(const std::string& what) const { throw InputError(at_file(file_, what)); }
  void require(bool ok, const std::string& what) const {
    if (!ok) fail(what);
  }
  [[nodiscard]] bool live_keyframe(KeyFrameId id) const { return map_.keyframes.contains(id); }
  [[nodiscard]] bool issued_keyframe(KeyFrameId id) const {
    return id >= 0 && id < map_.next_keyframe_id;
  }
  [[nodiscard]] bool issued_point(MapPointId id) const {
    return id >= 0 && id < map_.next_point_id;
  }

  void check_loops() const {
    const LoopCloser::State& loops = state_.loops;
    for (const auto& [a, b] : loops.loop_edges) {
      require(issued_keyframe(a) && issued_keyframe(b) && a != b,
              "a loop edge names a keyframe never made");
    }
    require(loops.last_loop_keyframe == kNoId || issued_keyframe(loops.last_loop_keyframe),
            "the last loop names a keyframe never made");
    if (!loops.pending) return;
    require(loops.pending_count > 0, "the pending loop has no count");
    for (KeyFrameId k : loops.pending_group) {
      require(issued_keyframe(k), "the pending loop names a keyframe never made");
    }
  }

  void check_sensor_values() const {
    const PinholeCamera& c = state_.sensor.camera;
    require(c.width > 0 && c.height > 0 && c.fx > 0.0 && c.fy > 0.0,
            "the map's camera has no valid image size or focal length");
    require(state_.sensor.orb_levels >= 1 && state_.sensor.orb_levels <= 64 &&
                state_.sensor.orb_scale_factor > 1.0,
            "the map's ORB pyramid is invalid");
  }

  void check_frame(const Frame& frame, const std::string& name) const {
    for (const Feature& f : frame.features) {
      require(f.octave >= 0 && f.octave < state_.sensor.orb_levels,
              name + " has a feature at octave " + std::to_string(f.octave) + " of " +
                  std::to_string(state_.sensor.orb_levels));
      require(std::abs(f.pixel.x()) < kMaxPixel && std::abs(f.pixel.y()) < kMaxPixel,
              name + " has a feature far outside the image");
    }
  }

  void check_keyframe(KeyFrameId id, const KeyFrame& kf) const {
    const std::string name = "keyframe " + std::to_string(id);
    require(kf.id == id && issued_keyframe(id), name + ": id not issued by this map");
    check_frame(kf.frame, name);
    for (MapPointId p : kf.points) {
      require(p == kNoId || map_.points.contains(p), name + " refers to a missing map point");
    }
    for (const auto& [other, weight] : kf.covisibility) {
      require(live_keyframe(other) && other != id, name + " has a covisibility edge to nothing");
    }
    require(kf.parent == kNoId || (live_keyframe(kf.parent) && kf.parent != id),
            name + " has a missing parent");
    for (KeyFrameId child : kf.children) {
      require(live_keyframe(child) && map_.keyframes.at(child).parent == id,
              name + " has a child that is not its child");
    }
  }

  void check_point(MapPointId id, const MapPoint& p) const {
    const std::string name = "map point " + std::to_string(id);
    require(p.id == id && issued_point(id), name + ": id not issued by this map");
    for (const auto& [keyframe, feature] : p.observations) {
      require(live_keyframe(keyframe) && feature >= 0 &&
                  static_cast<std::size_t>(feature) < map_.keyframes.at(keyframe).frame.size(),
              name + " has an observation that no keyframe feature holds");
    }
    require(p.first_keyframe == kNoId || issued_keyframe(p.first_keyframe),
            name + " has a first keyframe not issued by this map");
  }

  void check_erased() const {
    for (const auto& [id, erased] : map_.erased) {
      const std::string name = "erased keyframe " + std::to_string(id);
      require(issued_keyframe(id) && !live_keyframe(id), name + " is live or not issued");
      // Its chain of parents ends at a live keyframe (world_from_keyframe walks it).
      KeyFrameId walker = id;
      for (std::size_t steps = 0; !live_keyframe(walker); ++steps) {
        const auto next = map_.erased.find(walker);
        require(next != map_.erased.end() && steps <= map_.erased.size(),
                name + ": its parents lead to no live keyframe");
        walker = next->second.parent;
      }
    }
  }

  void check_invariants() const {
    MapStore store;
    store.restore(map_);
    const std::vector<std::string> problems = store.invariant_violations();
    if (!problems.empty()) fail("inconsistent map: " + problems.front());
  }

  void check_vocabulary(const Vocabulary::State& vocabulary) const {
    const auto nodes = static_cast<std::int64_t>(vocabulary.nodes.size());
    require(vocabulary.words >= 0 && vocabulary.words <= nodes,
            "the vocabulary has more words than nodes");
    require((vocabulary.words == 0) == (nodes == 0), "the vocabulary has nodes but no words");
    for (std::int64_t n = 0; n < nodes; ++n) {
      const Vocabulary::Node& node = vocabulary.nodes[static_cast<std::size_t>(n)];
      // Children after their parent: descending the tree always ends.
      for (int child : node.children) {
        require(child > n && child < nodes,
                "vocabulary node " + std::to_string(n) + " has a child out of order");
      }
      const bool leaf = node.children.empty();
      require(leaf ? node.word >= 0 && node.word < vocabulary.words : node.word == -1,
              "vocabulary node " + std::to_string(n) + " has a wrong word");
    }
  }

 public:
  // Public: a vocabulary file is checked with this alone (its state has an empty map).
  void check_index() const {
    const KeyframeIndex::State& index = state_.index;
    check_vocabulary(index.vocabulary);
    require(index.idf.size() == static_cast<std::size_t>(index.vocabulary.words),
            "the index has " + std::to_string(index.idf.size()) + " idf values for " +
                std::to_string(index.vocabulary.words) + " words");
    for (const auto& [keyframe, vector] : index.vectors) {
      const std::string name = "the index vector of keyframe " + std::to_string(keyframe);
      require(live_keyframe(keyframe), name + ": no such keyframe");
      for (std::size_t i = 0; i < vector.size(); ++i) {
        require(vector[i].first >= 0 && vector[i].first < index.vocabulary.words &&
                    (i == 0 || vector[i - 1].first < vector[i].first),
                name + " has words out of order or range");
      }
    }
  }

 private:
  void check_tracker() const {
    const Tracker::State& tracker = state_.tracker;
    if (tracker.last) {
      check_frame(tracker.last->frame, "the last frame");
      for (MapPointId p : tracker.last->matches) {
        require(p == kNoId || issued_point(p), "the last frame matches an unknown point");
      }
    }
    require(!tracker.velocity || tracker.last, "a velocity without a last frame");
    // Frames are anchored to the reference keyframe: it must resolve (live or erased).
    const KeyFrameId reference = tracker.reference_keyframe;
    require(reference == kNoId ? !tracker.last
                               : live_keyframe(reference) || map_.erased.contains(reference),
            "tracking's reference keyframe " + std::to_string(reference) + " is not in the map");
    for (MapPointId p : state_.mapper.recent_points) {
      require(issued_point(p), "a recent point was not issued by this map");
    }
  }

  void check_run() const {
    for (std::size_t i = 0; i < state_.reports.size(); ++i) {
      require(state_.reports[i].index == i, "report " + std::to_string(i) + " is of frame " +
                                                std::to_string(state_.reports[i].index));
    }
    require(state_.anchors.size() <= state_.reports.size(), "more frame poses than frames");
    for (const SlamSystem::FrameAnchor& anchor : state_.anchors) {
      require(anchor.reference == kNoId || live_keyframe(anchor.reference) ||
                  map_.erased.contains(anchor.reference),
              "a frame pose refers to keyframe " + std::to_string(anchor.reference) +
                  ", which the map does not know");
    }
  }

  const SlamState& state_;
  const MapStore::State& map_;
  const std::filesystem::path& file_;
};

}  // namespace

void check_state(const SlamState& state, const std::filesystem::path& file) {
  StateChecker(state, file).check();
}

void check_index(const KeyframeIndex::State& index, const std::filesystem::path& file) {
  SlamState state;
  state.index = index;
  StateChecker(state, file).check_index();
}

}  // namespace minemap::slam
