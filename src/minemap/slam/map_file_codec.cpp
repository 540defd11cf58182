#include "minemap/slam/map_file_codec.hpp"

#include <cmath>

#include "minemap/core/error.hpp"

namespace minemap::slam {

void ByteReader::fail(const std::string& what) const {
  throw InputError(at_file(file_, what + " (payload byte " + std::to_string(offset_) + ")"));
}

std::uint64_t ByteReader::little_endian(int bytes, const char* what) {
  if (remaining() < static_cast<std::size_t>(bytes)) {
    fail(std::string("the map ends early while reading ") + what);
  }
  std::uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | data_[offset_ + static_cast<std::size_t>(i)];
  offset_ += static_cast<std::size_t>(bytes);
  return v;
}

float ByteReader::f32(const char* what) {
  const float v = std::bit_cast<float>(u32(what));
  if (!std::isfinite(v)) fail(std::string("non-finite ") + what);
  return v;
}

double ByteReader::f64(const char* what) {
  const double v = std::bit_cast<double>(u64(what));
  if (!std::isfinite(v)) fail(std::string("non-finite ") + what);
  return v;
}

bool ByteReader::flag(const char* what) {
  const std::uint8_t v = u8(what);
  if (v > 1) fail(std::string(what) + " is " + std::to_string(v) + ", not 0 or 1");
  return v == 1;
}

std::size_t ByteReader::count(std::size_t min_bytes_each, const char* what) {
  const std::uint64_t n = u64(what);
  if (n > remaining() / min_bytes_each) {
    fail(std::string(what) + " " + std::to_string(n) + " exceeds what the remaining " +
         std::to_string(remaining()) + " bytes can hold");
  }
  return static_cast<std::size_t>(n);
}

void ByteReader::section(const char (&tag)[5]) {
  const std::uint32_t expected =
      static_cast<std::uint32_t>(tag[0]) | static_cast<std::uint32_t>(tag[1]) << 8 |
      static_cast<std::uint32_t>(tag[2]) << 16 | static_cast<std::uint32_t>(tag[3]) << 24;
  if (u32("a section tag") != expected) fail(std::string("section ") + tag + " missing");
}

namespace {

// Smallest encoded sizes, for ByteReader::count.
constexpr std::size_t kFeatureBytes = 16 + 4 + 4 + 24 + 32;  // with its descriptor
constexpr std::size_t kIdBytes = 8;
constexpr std::size_t kEdgeBytes = 12;      // id, weight or feature
constexpr std::size_t kKeyframeBytes = 48;  // id, frame header, pose: far fewer than written
constexpr std::size_t kPointBytes = 48;
constexpr std::size_t kRigidBytes = 56;
constexpr std::size_t kNodeBytes = 32 + 8 + 4;
constexpr std::size_t kReportBytes = 8 + 8 + 1 + 4 * 4 + 1 + 4 + 8 + 3 + 6 * 8;

void section(ByteWriter& out, const char (&tag)[5]) {
  for (int i = 0; i < 4; ++i) out.u8(static_cast<std::uint8_t>(tag[i]));
}

void write_vector3(ByteWriter& out, const Eigen::Vector3d& v) {
  for (int i = 0; i < 3; ++i) out.f64(v[i]);
}

Eigen::Vector3d read_vector3(ByteReader& in, const char* what) {
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) v[i] = in.f64(what);
  return v;
}

void write_rigid(ByteWriter& out, const Rigid3d& t) {
  const Eigen::Quaterniond& q = t.rotation();
  out.f64(q.x());
  out.f64(q.y());
  out.f64(q.z());
  out.f64(q.w());
  write_vector3(out, t.translation());
}

Rigid3d read_rigid(ByteReader& in, const char* what) {
  const double x = in.f64(what), y = in.f64(what), z = in.f64(what), w = in.f64(what);
  const Eigen::Quaterniond q(w, x, y, z);
  if (std::abs(q.norm() - 1.0) > 1e-6) in.fail(std::string(what) + ": not a unit quaternion");
  return Rigid3d::from_unit(q, read_vector3(in, what));
}

void write_descriptor(ByteWriter& out, const Descriptor& d) {
  for (std::uint64_t word : d) out.u64(word);
}

Descriptor read_descriptor(ByteReader& in) {
  Descriptor d;
  for (std::uint64_t& word : d) word = in.u64("a descriptor");
  return d;
}

void write_frame(ByteWriter& out, const Frame& frame) {
  out.u64(frame.index);
  out.f64(frame.timestamp_s);
  out.i32(frame.rejected_on_dust);
  out.count(frame.features.size());
  for (const Feature& f : frame.features) {
    out.f64(f.pixel.x());
    out.f64(f.pixel.y());
    out.i32(f.octave);
    out.f32(f.angle_rad);
    out.f64(f.depth_m);
    out.f64(f.u_right);
    out.f64(f.stereo_weight);
  }
  for (const Descriptor& d : frame.descriptors) write_descriptor(out, d);
}

Frame read_frame(ByteReader& in) {
  Frame frame;
  frame.index = static_cast<std::size_t>(in.u64("a frame index"));
  frame.timestamp_s = in.f64("a frame time stamp");
  frame.rejected_on_dust = in.i32("a frame's dust count");
  frame.features.resize(in.count(kFeatureBytes, "feature count"));
  for (Feature& f : frame.features) {
    f.pixel.x() = in.f64("a feature pixel");
    f.pixel.y() = in.f64("a feature pixel");
    f.octave = in.i32("a feature octave");
    f.angle_rad = in.f32("a feature angle");
    f.depth_m = in.f64("a feature depth");
    f.u_right = in.f64("a feature u_right");
    f.stereo_weight = in.f64("a feature stereo weight");
  }
  frame.descriptors.resize(frame.features.size());
  for (Descriptor& d : frame.descriptors) d = read_descriptor(in);
  return frame;
}

void write_edges(ByteWriter& out, const std::map<std::int64_t, int>& edges) {
  out.count(edges.size());
  for (const auto& [id, value] : edges) {
    out.i64(id);
    out.i32(value);
  }
}

std::map<std::int64_t, int> read_edges(ByteReader& in, const char* what) {
  std::map<std::int64_t, int> edges;
  const std::size_t n = in.count(kEdgeBytes, what);
  for (std::size_t i = 0; i < n; ++i) {
    const std::int64_t id = in.i64(what);
    if (!edges.emplace(id, in.i32(what)).second) in.fail(std::string(what) + ": id repeated");
  }
  return edges;
}

void write_ids(ByteWriter& out, const std::vector<std::int64_t>& ids) {
  out.count(ids.size());
  for (std::int64_t id : ids) out.i64(id);
}

std::vector<std::int64_t> read_ids(ByteReader& in, const char* what) {
  std::vector<std::int64_t> ids(in.count(kIdBytes, what));
  for (std::int64_t& id : ids) id = in.i64(what);
  return ids;
}

void write_keyframe(ByteWriter& out, const KeyFrame& kf) {
  out.i64(kf.id);
  write_frame(out, kf.frame);
  write_rigid(out, kf.camera_from_world);
  for (MapPointId p : kf.points) out.i64(p);  // one per feature
  write_edges(out, kf.covisibility);
  out.i64(kf.parent);
  write_ids(out, {kf.children.begin(), kf.children.end()});
}

KeyFrame read_keyframe(ByteReader& in) {
  KeyFrame kf;
  kf.id = in.i64("a keyframe id");
  kf.frame = read_frame(in);
  kf.camera_from_world = read_rigid(in, "a keyframe pose");
  kf.points.resize(kf.frame.size());
  for (MapPointId& p : kf.points) p = in.i64("a keyframe's point id");
  kf.covisibility = read_edges(in, "covisibility edge count");
  kf.parent = in.i64("a keyframe parent");
  const std::vector<std::int64_t> children = read_ids(in, "child count");
  kf.children.insert(children.begin(), children.end());
  if (kf.children.size() != children.size()) in.fail("a keyframe's child repeated");
  return kf;
}

void write_point(ByteWriter& out, const MapPoint& p) {
  out.i64(p.id);
  write_vector3(out, p.position_world);
  write_descriptor(out, p.descriptor);
  write_edges(out, p.observations);
  write_vector3(out, p.viewing_direction);
  out.f64(p.min_distance_m);
  out.f64(p.max_distance_m);
  out.i64(p.reference_keyframe);
  out.i64(p.first_keyframe);
  out.i32(p.visible);
  out.i32(p.found);
}

MapPoint read_point(ByteReader& in) {
  MapPoint p;
  p.id = in.i64("a map point id");
  p.position_world = read_vector3(in, "a map point position");
  p.descriptor = read_descriptor(in);
  p.observations = read_edges(in, "observation count");
  p.viewing_direction = read_vector3(in, "a viewing direction");
  p.min_distance_m = in.f64("a point's distance range");
  p.max_distance_m = in.f64("a point's distance range");
  p.reference_keyframe = in.i64("a point's reference keyframe");
  p.first_keyframe = in.i64("a point's first keyframe");
  p.visible = in.i32("a point's visible count");
  p.found = in.i32("a point's found count");
  return p;
}

void write_map(ByteWriter& out, const MapStore::State& map) {
  section(out, "MAPS");
  out.i64(map.next_keyframe_id);
  out.i64(map.next_point_id);
  out.count(map.keyframes.size());
  for (const auto& [id, kf] : map.keyframes) write_keyframe(out, kf);
  out.count(map.points.size());
  for (const auto& [id, p] : map.points) write_point(out, p);
  out.count(map.erased.size());
  for (const auto& [id, e] : map.erased) {
    out.i64(id);
    out.i64(e.parent);
    write_rigid(out, e.parent_from_keyframe);
  }
}

MapStore::State read_map(ByteReader& in) {
  in.section("MAPS");
  MapStore::State map;
  map.next_keyframe_id = in.i64("the next keyframe id");
  map.next_point_id = in.i64("the next point id");
  const std::size_t keyframes = in.count(kKeyframeBytes, "keyframe count");
  for (std::size_t i = 0; i < keyframes; ++i) {
    KeyFrame kf = read_keyframe(in);
    const KeyFrameId id = kf.id;
    if (!map.keyframes.emplace(id, std::move(kf)).second) in.fail("keyframe id repeated");
  }
  const std::size_t points = in.count(kPointBytes, "map point count");
  for (std::size_t i = 0; i < points; ++i) {
    MapPoint p = read_point(in);
    if (!map.points.emplace(p.id, std::move(p)).second) in.fail("map point id repeated");
  }
  const std::size_t erased = in.count(16 + kRigidBytes, "erased keyframe count");
  for (std::size_t i = 0; i < erased; ++i) {
    const KeyFrameId id = in.i64("an erased keyframe id");
    MapStore::ErasedKeyFrame e;
    e.parent = in.i64("an erased keyframe's parent");
    e.parent_from_keyframe = read_rigid(in, "an erased keyframe's pose");
    if (!map.erased.emplace(id, e).second) in.fail("erased keyframe id repeated");
  }
  return map;
}

}  // namespace

void write_index(ByteWriter& out, const KeyframeIndex::State& index) {
  section(out, "INDX");
  out.i32(index.vocabulary.words);
  out.count(index.vocabulary.nodes.size());
  for (const Vocabulary::Node& node : index.vocabulary.nodes) {
    write_descriptor(out, node.centre);
    out.count(node.children.size());
    for (int child : node.children) out.i32(child);
    out.i32(node.word);
  }
  out.count(index.idf.size());
  for (double idf : index.idf) out.f64(idf);
  out.count(index.vectors.size());
  for (const auto& [keyframe, vector] : index.vectors) {
    out.i64(keyframe);
    out.count(vector.size());
    for (const auto& [word, weight] : vector) {
      out.i32(word);
      out.f64(weight);
    }
  }
}

KeyframeIndex::State read_index(ByteReader& in) {
  in.section("INDX");
  KeyframeIndex::State index;
  index.vocabulary.words = in.i32("the vocabulary size");
  index.vocabulary.nodes.resize(in.count(kNodeBytes, "vocabulary node count"));
  for (Vocabulary::Node& node : index.vocabulary.nodes) {
    node.centre = read_descriptor(in);
    node.children.resize(in.count(4, "vocabulary child count"));
    for (int& child : node.children) child = in.i32("a vocabulary child");
    node.word = in.i32("a vocabulary word");
  }
  index.idf.resize(in.count(8, "idf count"));
  for (double& idf : index.idf) idf = in.f64("an idf");
  const std::size_t vectors = in.count(16, "keyframe vector count");
  for (std::size_t i = 0; i < vectors; ++i) {
    const KeyFrameId keyframe = in.i64("an indexed keyframe");
    BowVector vector(in.count(12, "word count"));
    for (auto& [word, weight] : vector) {
      word = in.i32("a word");
      weight = in.f64("a word weight");
    }
    if (!index.vectors.emplace(keyframe, std::move(vector)).second) {
      in.fail("indexed keyframe repeated");
    }
  }
  return index;
}

namespace {

void write_tracker(ByteWriter& out, const Tracker::State& tracker,
                   const LocalMapper::State& mapper) {
  section(out, "TRAK");
  out.flag(tracker.last.has_value());
  if (tracker.last) {
    write_frame(out, tracker.last->frame);
    write_rigid(out, tracker.last->camera_from_world);
    for (MapPointId p : tracker.last->matches) out.i64(p);  // one per feature
  }
  out.flag(tracker.velocity.has_value());
  if (tracker.velocity) write_rigid(out, *tracker.velocity);
  out.i64(tracker.reference_keyframe);
  out.u64(tracker.last_keyframe_frame);
  out.flag(tracker.last_relocalization_frame.has_value());
  if (tracker.last_relocalization_frame) out.u64(*tracker.last_relocalization_frame);
  write_ids(out, mapper.recent_points);
}

void read_tracker(ByteReader& in, Tracker::State& tracker, LocalMapper::State& mapper) {
  in.section("TRAK");
  if (in.flag("the last-frame flag")) {
    Tracker::LastFrame last;
    last.frame = read_frame(in);
    last.camera_from_world = read_rigid(in, "the last frame's pose");
    last.matches.resize(last.frame.size());
    for (MapPointId& p : last.matches) p = in.i64("a last-frame match");
    tracker.last = std::move(last);
  }
  if (in.flag("the velocity flag")) tracker.velocity = read_rigid(in, "the velocity");
  tracker.reference_keyframe = in.i64("tracking's reference keyframe");
  tracker.last_keyframe_frame = static_cast<std::size_t>(in.u64("the last keyframe's frame"));
  if (in.flag("the relocalization flag")) {
    tracker.last_relocalization_frame = static_cast<std::size_t>(in.u64("a relocalization"));
  }
  mapper.recent_points = read_ids(in, "recent point count");
}

void write_loops(ByteWriter& out, const LoopCloser::State& loops) {
  section(out, "LOOP");
  out.count(loops.loop_edges.size());
  for (const auto& [a, b] : loops.loop_edges) {
    out.i64(a);
    out.i64(b);
  }
  out.i64(loops.last_loop_keyframe);
  out.flag(loops.pending);
  if (!loops.pending) return;
  write_ids(out, loops.pending_group);
  write_rigid(out, loops.pending_correction);
  out.i32(loops.pending_count);
}

void read_loops(ByteReader& in, LoopCloser::State& loops) {
  in.section("LOOP");
  loops.loop_edges.resize(in.count(16, "loop edge count"));
  for (auto& [a, b] : loops.loop_edges) {
    a = in.i64("a loop edge");
    b = in.i64("a loop edge");
  }
  loops.last_loop_keyframe = in.i64("the last loop keyframe");
  loops.pending = in.flag("the pending-loop flag");
  if (!loops.pending) return;
  loops.pending_group = read_ids(in, "pending loop group count");
  loops.pending_correction = read_rigid(in, "the pending loop correction");
  loops.pending_count = in.i32("the pending loop count");
}

void write_report(ByteWriter& out, const FrameReport& r) {
  out.u64(r.index);
  out.f64(r.timestamp_s);
  out.u8(static_cast<std::uint8_t>(r.state));
  for (int v : {r.features, r.features_with_depth, r.dust_specks, r.rejected_on_dust}) out.i32(v);
  out.flag(r.contrast_normalized);
  out.i32(r.inliers);
  out.i64(r.new_keyframe);
  out.flag(r.keyframe_declined);
  out.flag(r.waited_for_mapping);
  out.flag(r.loop_closed);
  const StageTimes& t = r.times;
  for (double ms : {t.extraction_ms, t.frame_to_frame_ms, t.relocalization_ms, t.local_map_ms,
                    t.local_mapping_ms, r.total_ms}) {
    out.f64(ms);
  }
}

FrameReport read_report(ByteReader& in) {
  FrameReport r;
  r.index = static_cast<std::size_t>(in.u64("a report's frame index"));
  r.timestamp_s = in.f64("a report's time stamp");
  const std::uint8_t state = in.u8("a tracking state");
  if (state > static_cast<std::uint8_t>(TrackingState::kLost)) in.fail("unknown tracking state");
  r.state = static_cast<TrackingState>(state);
  for (int* v : {&r.features, &r.features_with_depth, &r.dust_specks, &r.rejected_on_dust}) {
    *v = in.i32("a report count");
  }
  r.contrast_normalized = in.flag("a report flag");
  r.inliers = in.i32("a report's inliers");
  r.new_keyframe = in.i64("a report's keyframe");
  r.keyframe_declined = in.flag("a report flag");
  r.waited_for_mapping = in.flag("a report flag");
  r.loop_closed = in.flag("a report flag");
  StageTimes& t = r.times;
  for (double* ms : {&t.extraction_ms, &t.frame_to_frame_ms, &t.relocalization_ms, &t.local_map_ms,
                     &t.local_mapping_ms, &r.total_ms}) {
    *ms = in.f64("a report time");
  }
  return r;
}

void write_run(ByteWriter& out, const SlamState& state) {
  section(out, "RUNS");
  out.count(state.reports.size());
  for (const FrameReport& r : state.reports) write_report(out, r);
  out.count(state.anchors.size());
  for (const SlamSystem::FrameAnchor& a : state.anchors) {
    out.f64(a.timestamp_s);
    out.i64(a.reference);
    write_rigid(out, a.keyframe_from_camera);
  }
}

void read_run(ByteReader& in, SlamState& state) {
  in.section("RUNS");
  state.reports.resize(in.count(kReportBytes, "report count"));
  for (FrameReport& r : state.reports) r = read_report(in);
  state.anchors.resize(in.count(16 + kRigidBytes, "anchor count"));
  for (SlamSystem::FrameAnchor& a : state.anchors) {
    a.timestamp_s = in.f64("an anchor's time stamp");
    a.reference = in.i64("an anchor's keyframe");
    a.keyframe_from_camera = read_rigid(in, "an anchor's pose");
  }
}

void write_sensor(ByteWriter& out, const SlamSensor& sensor) {
  section(out, "SENS");
  const PinholeCamera& c = sensor.camera;
  out.i32(c.width);
  out.i32(c.height);
  const Distortion& d = c.distortion;
  for (double v : {c.fx, c.fy, c.cx, c.cy, d.k1, d.k2, d.p1, d.p2, d.k3}) out.f64(v);
  out.i32(sensor.orb_levels);
  out.f64(sensor.orb_scale_factor);
}

SlamSensor read_sensor(ByteReader& in) {
  in.section("SENS");
  SlamSensor sensor;
  PinholeCamera& c = sensor.camera;
  c.width = in.i32("the image width");
  c.height = in.i32("the image height");
  Distortion& d = c.distortion;
  for (double* v : {&c.fx, &c.fy, &c.cx, &c.cy, &d.k1, &d.k2, &d.p1, &d.p2, &d.k3}) {
    *v = in.f64("a camera parameter");
  }
  sensor.orb_levels = in.i32("the ORB levels");
  sensor.orb_scale_factor = in.f64("the ORB scale factor");
  return sensor;
}

}  // namespace

void write_payload(ByteWriter& out, const SlamState& state) {
  write_sensor(out, state.sensor);
  write_map(out, state.map);
  write_index(out, state.index);
  write_tracker(out, state.tracker, state.mapper);
  write_loops(out, state.loops);
  write_run(out, state);
}

SlamState read_payload(ByteReader& in) {
  SlamState state;
  state.sensor = read_sensor(in);
  state.map = read_map(in);
  state.index = read_index(in);
  read_tracker(in, state.tracker, state.mapper);
  read_loops(in, state.loops);
  read_run(in, state);
  if (in.remaining() != 0) in.fail("unread bytes at the end of the payload");
  return state;
}

}  // namespace minemap::slam
