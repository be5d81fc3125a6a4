#include <algorithm>
#include <cmath>
#include <limits>

#include "rgbdhand/error.h"
#include "rgbdhand/synth.h"
#include "rgbdhand/synth_random.h"

namespace rgbdhand {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

/// Depth tolerance of the fingertip visibility test, metres.
constexpr double kVisibleToleranceM = 0.004;

cv::Vec3f Jitter(const cv::Vec3f& c, double amount, SynthRng& rng) {
  cv::Vec3f out;
  for (int i = 0; i < 3; ++i)
    out[i] = static_cast<float>(std::clamp(c[i] + rng.Uniform(-amount, amount), 0.0, 1.0));
  return out;
}

// Materials (BGR albedo). Wood and cardboard are deliberately skin-like.
const cv::Vec3f kWood{0.30f, 0.48f, 0.70f};
const cv::Vec3f kCardboard{0.38f, 0.55f, 0.72f};
const cv::Vec3f kMetal{0.55f, 0.55f, 0.55f};
const cv::Vec3f kWhite{0.85f, 0.86f, 0.86f};

cv::Vec3f RandomClutterMaterial(SynthRng& rng) {
  switch (rng.UniformInt(0, 4)) {
    case 0:
      return Jitter(kWood, 0.06, rng);
    case 1:
      return Jitter(kCardboard, 0.05, rng);
    case 2:
      return Jitter(kMetal, 0.1, rng);
    case 3:
      return Jitter(kWhite, 0.05, rng);
    default:
      return {static_cast<float>(rng.Uniform(0.05, 0.9)),
              static_cast<float>(rng.Uniform(0.05, 0.9)),
              static_cast<float>(rng.Uniform(0.05, 0.9))};
  }
}

cv::Matx33d Yaw(double a) {  // about the camera's vertical (y) axis
  const double c = std::cos(a), s = std::sin(a);
  return {c, 0, s, 0, 1, 0, -s, 0, c};
}

/// A smooth scalar path: two sinusoids.
struct Wave {
  double amplitude[2] = {0, 0};
  double frequency_hz[2] = {0, 0};
  double phase[2] = {0, 0};
  double At(double t) const {
    return amplitude[0] * std::sin(2 * kPi * frequency_hz[0] * t + phase[0]) +
           amplitude[1] * std::sin(2 * kPi * frequency_hz[1] * t + phase[1]);
  }
  static Wave Random(double amplitude, SynthRng& rng) {
    Wave w;
    for (int i = 0; i < 2; ++i) {
      w.amplitude[i] = amplitude * rng.Uniform(0.3, 1.0) / (i + 1);
      w.frequency_hz[i] = rng.Uniform(0.08, 0.35) * (i + 1);
      w.phase[i] = rng.Uniform(0, 2 * kPi);
    }
    return w;
  }
};

// ---- Objects -----------------------------------------------------------------------------------

/// Support function of a solid: the largest p . u over its points (u unit).
double Support(const Primitive& p, const cv::Vec3d& u) {
  switch (p.shape) {
    case PrimitiveShape::kSphere:
      return p.center_m.dot(u) + p.radius_m;
    case PrimitiveShape::kCapsule:
      return std::max(p.center_m.dot(u), p.end_m.dot(u)) + p.radius_m;
    case PrimitiveShape::kEllipsoid: {
      const cv::Vec3d l = p.rotation.t() * u;
      return p.center_m.dot(u) +
             std::sqrt(std::pow(p.size_m[0] * l[0], 2) + std::pow(p.size_m[1] * l[1], 2) +
                       std::pow(p.size_m[2] * l[2], 2));
    }
    case PrimitiveShape::kBox: {
      const cv::Vec3d l = p.rotation.t() * u;
      return p.center_m.dot(u) + p.size_m[0] * std::abs(l[0]) + p.size_m[1] * std::abs(l[1]) +
             p.size_m[2] * std::abs(l[2]);
    }
    case PrimitiveShape::kCylinder: {
      const cv::Vec3d axis = p.rotation * cv::Vec3d(0, 1, 0);
      const double au = axis.dot(u);
      return p.center_m.dot(u) + p.half_height_m * std::abs(au) +
             p.radius_m * std::sqrt(std::max(0.0, 1 - au * au));
    }
    case PrimitiveShape::kPlane:
      break;
  }
  return std::numeric_limits<double>::infinity();
}

double Support(const std::vector<Primitive>& parts, const cv::Vec3d& u) {
  double s = -std::numeric_limits<double>::infinity();
  for (const Primitive& p : parts) s = std::max(s, Support(p, u));
  return s;
}

/// Unit directions spread evenly over the sphere (Fibonacci lattice).
const std::vector<cv::Vec3d>& SphereDirections() {
  static const std::vector<cv::Vec3d> dirs = [] {
    constexpr int kCount = 72;
    std::vector<cv::Vec3d> d;
    const double golden = kPi * (3.0 - std::sqrt(5.0));
    for (int i = 0; i < kCount; ++i) {
      const double y = 1.0 - 2.0 * (i + 0.5) / kCount;
      const double r = std::sqrt(1.0 - y * y);
      d.emplace_back(r * std::cos(golden * i), y, r * std::sin(golden * i));
    }
    return d;
  }();
  return dirs;
}

/// Points on the surfaces of (convex, bounded) solids: rays from outside towards each centre.
std::vector<cv::Vec3d> SurfaceSamples(const std::vector<Primitive>& parts) {
  std::vector<cv::Vec3d> out;
  for (const Primitive& p : parts) {
    const auto sphere = p.BoundingSphere();
    if (!sphere) continue;
    const double reach = 2 * sphere->second + 0.01;
    for (const cv::Vec3d& d : SphereDirections()) {
      const cv::Vec3d origin = sphere->first + reach * d;
      if (const auto t = IntersectRay(p, origin, -d)) out.push_back(origin - *t * d);
    }
    // Edges and corners, which rays towards the centre rarely hit but which poke out first.
    if (p.shape == PrimitiveShape::kBox) {
      for (int i = 0; i < 27; ++i) {
        const cv::Vec3d f(i % 3 - 1.0, (i / 3) % 3 - 1.0, i / 9 - 1.0);
        if (std::abs(f[0]) + std::abs(f[1]) + std::abs(f[2]) < 2) continue;  // not on an edge
        out.push_back(p.center_m + p.rotation * cv::Vec3d(f[0] * p.size_m[0], f[1] * p.size_m[1],
                                                          f[2] * p.size_m[2]));
      }
    } else if (p.shape == PrimitiveShape::kCylinder) {
      for (int i = 0; i < 24; ++i) {
        const double a = i * kPi / 12;
        for (const double end : {-1.0, 1.0}) {
          out.push_back(p.center_m + p.rotation * cv::Vec3d(p.radius_m * std::cos(a),
                                                            end * p.half_height_m,
                                                            p.radius_m * std::sin(a)));
        }
      }
    }
  }
  return out;
}

/// Clearance between an object (its primitives and surface samples, relative to `center`) and
/// other solids: the smallest signed distance of an object surface sample to a solid, and of a
/// capsule's axis (less its radius) to the object. Negative: they intersect.
double Clearance(const std::vector<Primitive>& object_local, const std::vector<cv::Vec3d>& samples,
                 const cv::Vec3d& center, double object_radius,
                 const std::vector<const Primitive*>& solids) {
  double d = std::numeric_limits<double>::infinity();
  for (const Primitive* s : solids) {
    const auto sphere = s->BoundingSphere();
    if (!sphere) continue;
    const double far = cv::norm(sphere->first - center) - sphere->second - object_radius;
    if (far > d || far > 0.05) continue;  // cannot be the nearest, or far away
    for (const cv::Vec3d& q : samples) d = std::min(d, SignedDistance(*s, center + q));
    if (s->shape == PrimitiveShape::kCapsule) {
      for (int i = 0; i <= 4; ++i) {
        const cv::Vec3d a = s->center_m + (i / 4.0) * (s->end_m - s->center_m) - center;
        for (const Primitive& o : object_local) d = std::min(d, SignedDistance(o, a) - s->radius_m);
      }
    }
  }
  return d;
}

/// A held object for one gesture segment: what is drawn once, the pose follows the hand.
struct HeldObject {
  ObjectSpec spec;     // category, size, colour, id; centre and rotation set per frame
  double yaw_rad = 0;  // mug: offset from the away-from-the-hand direction, within +-60 deg
  cv::Vec3d tilt_axis{1, 0, 0};
  double tilt_rad = 0;     // up axis tilt from camera -y, <= 15 deg
  double gap_m = 0.01;     // side surface to the hand's nearest parts
  double behind_m = 0.02;  // nearest object surface behind the fist's nearest point, along z
  double lift = 0;         // object centre above (-) or below (+) the palm centre, in heights
};

constexpr double kHeldTiltMaxDeg = 15;
constexpr double kMugHandleYawMaxDeg = 60;

/// Places a held object beside the fist (docs/synth.md, "Objects"): upright within the segment's
/// tilt, on the thumb side (else the other side), its nearest surface `behind_m` behind the fist's
/// nearest point along z, then slid sideways until its clearance to the hand is `gap_m`. The side
/// is switched when the object would cut into an obstacle (the arm, the body, another hand).
ObjectSpec PlaceHeldObject(const HeldObject& held, const HandGeometry& hand, HandSide side,
                           const std::vector<const Primitive*>& obstacles) {
  const cv::Vec3d y_h = cv::normalize(hand.palm_center_m - hand.wrist_m);
  cv::Vec3d x_h = y_h.cross(hand.palm_normal);  // towards the thumb for a right hand
  if (side == HandSide::kLeft) x_h = -x_h;
  const double thumb_sign = x_h[0] >= 0 ? 1.0 : -1.0;
  std::vector<const Primitive*> hand_parts;
  for (const Primitive& p : hand.parts) hand_parts.push_back(&p);
  const double hand_near_z = -Support(hand.parts, {0, 0, -1});

  ObjectSpec best = held.spec;
  double best_obstacle = -std::numeric_limits<double>::infinity();
  // Candidates in order of preference: the thumb side, the other side; then each again turned by
  // 90 degrees (a mug: its handle straight away from the hand), then raised until its bottom is
  // near the palm centre (clear of the forearm below), for objects too deep or too long to clear
  // the arm and body as drawn.
  struct Candidate {
    double sign, yaw_rad, lift;
  };
  const bool mug = held.spec.category == ObjectCategory::kMug;
  const double turned = mug ? 0.0 : held.yaw_rad + 0.5 * kPi;
  const Candidate candidates[] = {
      {thumb_sign, held.yaw_rad, held.lift}, {-thumb_sign, held.yaw_rad, held.lift},
      {thumb_sign, turned, held.lift},       {-thumb_sign, turned, held.lift},
      {thumb_sign, held.yaw_rad, -0.45},     {-thumb_sign, held.yaw_rad, -0.45},
      {thumb_sign, turned, -0.45},           {-thumb_sign, turned, -0.45}};
  for (const Candidate& candidate : candidates) {
    const double sign = candidate.sign;
    const cv::Vec3d u(sign, 0, 0);
    ObjectSpec spec = held.spec;
    double yaw = candidate.yaw_rad;
    if (mug && sign < 0) yaw += kPi;  // the handle (local +x) away from the hand
    spec.rotation = AxisAngle(held.tilt_axis, held.tilt_rad) * Yaw(yaw);
    spec.center_m = {0, 0, 0};
    const std::vector<Primitive> local = ObjectPrimitives(spec);
    const std::vector<cv::Vec3d> samples = SurfaceSamples(local);
    double radius = 0;
    for (const cv::Vec3d& q : samples) radius = std::max(radius, cv::norm(q));
    cv::Vec3d c;
    c[2] = hand_near_z + held.behind_m + Support(local, {0, 0, -1});
    c[1] = hand.palm_center_m[1] + candidate.lift * spec.size_m[1];
    // Start where the projections on u are `gap_m` apart (the true clearance is then >= gap_m),
    // then slide towards the hand until the clearance is the gap.
    const double hand_far = Support(hand.parts, u);
    double t = hand_far + held.gap_m + Support(local, -u);
    c[0] = sign * t;
    cv::Vec3d placed = c;
    for (int iteration = 0; iteration < 8; ++iteration) {
      const double g = Clearance(local, samples, c, radius, hand_parts);
      if (g >= 0.5 * held.gap_m) placed = c;
      if (!std::isfinite(g) || std::abs(g - held.gap_m) < 0.001) break;
      t -= g - held.gap_m;
      c[0] = sign * t;
    }
    spec.center_m = placed;
    const double obstacle = Clearance(local, samples, placed, radius, obstacles);
    if (obstacle > 0.002) return spec;
    if (obstacle > best_obstacle) {
      best_obstacle = obstacle;
      best = spec;
    }
  }
  return best;
}

struct Segment {
  double start_s = 0;
  Gesture gesture = Gesture::kOpen;
  HandJoints joints;
};

struct HandTrack {
  int id = 1;
  int person_index = 0;
  HandSide side = HandSide::kRight;
  double scale = 1;
  cv::Vec3d wrist_offset_m{0, 0, 0};  // from the person's feet
  double roll_rad = 0, tilt_rad = 0, tilt_axis_rad = 0;
  Wave path[3], roll_wave, tilt_wave;
  std::vector<Segment> segments;
  bool holds_object = false;     // ObjectMode::kHeld: a fist holding held[k] in segment k
  std::vector<HeldObject> held;  // parallel to segments
};

struct PersonTrack {
  PersonSpec spec;
  double skin_tone = 0;
  Wave sway;
};

/// A box on the floor (camera x and z), metres.
struct Footprint {
  double x_lo = 0, x_hi = 0, z_lo = 0, z_hi = 0;
  bool Overlaps(double x, double z, double radius) const {
    return x + radius > x_lo && x - radius < x_hi && z + radius > z_lo && z - radius < z_hi;
  }
};

/// How far a person (with sway, hand paths, held objects) can reach from the point between the
/// feet, metres: to camera -x (the person's right) and +x, towards the camera and away,
/// and the height of the highest joint that must stay in view.
struct PersonReach {
  std::vector<Footprint> boxes;  // relative to the feet: the body, each raised hand
  double top_height_m = 0;
  double front_m = 0;  // nearest reach towards the camera
  /// The u = x / z range the boxes span with the feet at (x, z), from the box corners.
  std::pair<double, double> SpanU(double x, double z) const {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const Footprint& b : boxes) {
      for (double bx : {b.x_lo, b.x_hi}) {
        for (double bz : {b.z_lo, b.z_hi}) {
          lo = std::min(lo, (x + bx) / (z + bz));
          hi = std::max(hi, (x + bx) / (z + bz));
        }
      }
    }
    return {lo, hi};
  }
  Footprint Bounds(double x, double z) const {
    Footprint f{x + boxes[0].x_lo, x + boxes[0].x_hi, z + boxes[0].z_lo, z + boxes[0].z_hi};
    for (const Footprint& b : boxes) {
      f.x_lo = std::min(f.x_lo, x + b.x_lo);
      f.x_hi = std::max(f.x_hi, x + b.x_hi);
      f.z_lo = std::min(f.z_lo, z + b.z_lo);
      f.z_hi = std::max(f.z_hi, z + b.z_hi);
    }
    return f;
  }
};

/// LayoutPeople's bounds: half width of a body with hanging arms (and the upper arms of raised
/// ones) per size_scale, and how far a hand reaches sideways or forwards from its wrist per scale.
constexpr double kBodyHalfWidth = 0.29;
constexpr double kHandReach = 0.19;

double WaveBound(const Wave& w) { return std::abs(w.amplitude[0]) + std::abs(w.amplitude[1]); }


}  // namespace

PersonGroundTruth ComputePersonGroundTruth(const PersonSpec& spec, double skin_tone,
                                           const cv::Mat& person_mask,
                                           const CameraIntrinsics& k) {
  if (person_mask.type() != CV_8UC1 || person_mask.size() != k.size()) {
    throw InvalidArgument(
        "ComputePersonGroundTruth: person_mask must be CV_8UC1 at the depth size");
  }
  PersonGroundTruth g;
  g.id = spec.id;
  g.skin_tone = skin_tone;
  g.feet_m = spec.feet_m;
  g.mask_area_px = cv::countNonZero(person_mask == spec.id);
  const std::array<cv::Vec3d, kBodyJointCount> joints = PersonJointPositions(spec);
  for (int j = 0; j < kBodyJointCount; ++j) {
    JointGroundTruth& t = g.joints[j];
    t.position_m = joints[j];
    if (!(t.position_m[2] > 0)) continue;  // behind the camera: no pixel, not visible
    const cv::Point2d px = Project(k, cv::Point3d(t.position_m));
    t.pixel = {px.y, px.x};
    if (!(std::abs(px.x) < 1e6 && std::abs(px.y) < 1e6)) continue;
    const int row = static_cast<int>(std::lround(px.y));
    const int col = static_cast<int>(std::lround(px.x));
    t.visible = row >= 0 && row < k.height && col >= 0 && col < k.width &&
                person_mask.at<uchar>(row, col) == spec.id;
  }
  return g;
}

namespace {

}  // namespace

std::string ToString(MotionMode mode) { return mode == MotionMode::kStatic ? "static" : "path"; }

std::optional<MotionMode> MotionModeFromString(std::string_view name) {
  if (name == "static") return MotionMode::kStatic;
  if (name == "path") return MotionMode::kPath;
  return std::nullopt;
}

std::string ToString(ObjectMode mode) {
  switch (mode) {
    case ObjectMode::kNone:
      return "none";
    case ObjectMode::kHeld:
      return "held";
    case ObjectMode::kTable:
      return "table";
  }
  return "unknown";
}

std::optional<ObjectMode> ObjectModeFromString(std::string_view name) {
  if (name == "none") return ObjectMode::kNone;
  if (name == "held") return ObjectMode::kHeld;
  if (name == "table") return ObjectMode::kTable;
  return std::nullopt;
}

std::vector<std::string> SynthParams::Validate() const {
  std::vector<std::string> p;
  const auto range = [&](bool ok, const std::string& msg) {
    if (!ok) p.push_back(msg);
  };
  range(frames >= 1 && frames <= 1000000,
        "frames must be in [1, 1000000] (got " + std::to_string(frames) + ")");
  range(hands_per_person == 1 || hands_per_person == 2,
        "hands_per_person must be 1 or 2 (got " + std::to_string(hands_per_person) + ")");
  range(people >= 1 && people <= 6, "people must be 1..6 (got " + std::to_string(people) + ")");
  for (const std::string& s : noise.Validate()) p.push_back(s);
  range(skin_tone < 0 || skin_tone <= 1, "skin_tone must be < 0 (random) or in [0, 1]");
  range(person_min_depth_m >= 0.6 && person_max_depth_m <= 4.0 &&
            person_min_depth_m <= person_max_depth_m,
        "person depth range must satisfy 0.6 <= min <= max <= 4.0");
  range(min_hand_depth_m >= 0.3 && max_hand_depth_m <= 4.0 && min_hand_depth_m <= max_hand_depth_m,
        "hand depth range must satisfy 0.3 <= min <= max <= 4.0");
  range(out_of_plane_cone_deg >= 0 && out_of_plane_cone_deg <= 80,
        "out_of_plane_cone_deg must be in [0, 80]");
  range(in_plane_range_deg >= 0 && in_plane_range_deg <= 180,
        "in_plane_range_deg must be in [0, 180]");
  range(hand_scale_min >= 0.5 && hand_scale_max <= 2.0 && hand_scale_min <= hand_scale_max,
        "hand scale range must satisfy 0.5 <= min <= max <= 2");
  range(joint_noise_deg >= 0 && joint_noise_deg <= 20, "joint_noise_deg must be in [0, 20]");
  range(frame_rate_hz >= 1 && frame_rate_hz <= 120, "frame_rate_hz must be in [1, 120]");
  if (frame_rate_hz >= 1) {
    const double interval_us = 1e6 / frame_rate_hz;
    range(timestamp_jitter_us >= 0 && timestamp_jitter_us < interval_us / 4,
          "timestamp_jitter_us must be in [0, frame interval / 4)");
    range(color_offset_max_us >= 0 && color_offset_max_us < interval_us / 4,
          "color_offset_max_us must be in [0, frame interval / 4)");
  }
  range(gesture_min_s > 0 && gesture_min_s <= gesture_max_s,
        "gesture durations must satisfy 0 < min <= max");
  range(transition_s >= 0 && transition_s < gesture_min_s,
        "transition_s must be in [0, gesture_min_s)");
  range(clutter_objects >= 0 && clutter_objects <= 30, "clutter_objects must be in [0, 30]");
  range(
      objects == ObjectMode::kNone || objects == ObjectMode::kHeld || objects == ObjectMode::kTable,
      "objects must be none, held or table");
  for (ObjectCategory c : object_categories) {
    range(static_cast<int>(c) >= 0 && static_cast<int>(c) < kObjectCategoryCount,
          "object_categories holds an unknown category (" + std::to_string(static_cast<int>(c)) +
              ")");
  }
  for (const std::string& s : hand_dimensions.Validate()) p.push_back(s);
  return p;
}

CameraIntrinsics ScaleIntrinsics(const CameraIntrinsics& k, cv::Size size) {
  if (size.width <= 0 || size.height <= 0 || k.width <= 0 || k.height <= 0) {
    throw InvalidArgument("ScaleIntrinsics: sizes must be positive");
  }
  const double sx = static_cast<double>(size.width) / k.width;
  const double sy = static_cast<double>(size.height) / k.height;
  CameraIntrinsics out = k;
  out.fx = k.fx * sx;
  out.fy = k.fy * sy;
  out.cx = (k.cx + 0.5) * sx - 0.5;
  out.cy = (k.cy + 0.5) * sy - 0.5;
  out.width = size.width;
  out.height = size.height;
  out.distortion = {};
  return out;
}

FrameGroundTruth ComputeGroundTruth(const Scene& scene, const RenderedView& depth_view,
                                    const CameraIntrinsics& k) {
  if (depth_view.z_m.type() != CV_64FC1 || depth_view.primitive.type() != CV_32SC1 ||
      depth_view.z_m.size() != k.size()) {
    throw InvalidArgument(
        "ComputeGroundTruth: depth_view must be a RasterizeScene() result at the depth size");
  }
  FrameGroundTruth gt;
  const int n_prims = static_cast<int>(scene.primitives.size());
  std::vector<int> area(256, 0);
  std::vector<int> object_area(256, 0);
  for (int row = 0; row < k.height; ++row) {
    const int* id = depth_view.primitive.ptr<int>(row);
    for (int col = 0; col < k.width; ++col) {
      if (id[col] >= 0 && id[col] < n_prims) {
        const Primitive& p = scene.primitives[id[col]];
        ++area[std::clamp(p.hand_id, 0, 255)];
        ++object_area[std::clamp(p.object_id, 0, 255)];
      }
    }
  }
  for (const SceneObject& o : scene.objects) {
    ObjectGroundTruth g;
    g.id = o.spec.id;
    g.category = o.spec.category;
    g.hand_id = o.hand_id;
    g.center_m = o.spec.center_m;
    const cv::Point2d px = Project(k, cv::Point3d(g.center_m));
    g.center_px = {px.y, px.x};
    g.distance_m = cv::norm(g.center_m);
    g.size_m = o.spec.size_m;
    g.mask_area_px = object_area[std::clamp(o.spec.id, 0, 255)];
    gt.objects.push_back(g);
  }
  for (const SceneHand& h : scene.hands) {
    HandGroundTruth g;
    g.id = h.id;
    g.person_id = h.person_id;
    g.side = h.side;
    g.gesture = h.gesture;
    g.in_transition = h.in_transition;
    g.palm_center_m = h.geometry.palm_center_m;
    const cv::Point2d palm_px = Project(k, cv::Point3d(g.palm_center_m));
    g.palm_center_px = {palm_px.y, palm_px.x};
    g.mask_area_px = area[std::clamp(h.id, 0, 255)];
    const std::array<bool, kFingerCount> extended = ExtendedFingers(h.gesture);
    for (int f = 0; f < kFingerCount; ++f) {
      FingertipGroundTruth& t = g.fingertips[f];
      t.finger = static_cast<Finger>(f);
      const cv::Vec3d c = h.geometry.tip_center_m[f];
      t.position_m = c - h.geometry.tip_radius_m[f] * (c / cv::norm(c));
      t.tip_m = h.geometry.tip_m[f];
      t.extended = extended[f];
      if (t.extended) g.extended_fingers.push_back(t.finger);
      const cv::Point2d px = Project(k, cv::Point3d(t.position_m));
      t.pixel = {px.y, px.x};
      const int row = static_cast<int>(std::lround(px.y));
      const int col = static_cast<int>(std::lround(px.x));
      if (t.position_m[2] > 0 && row >= 0 && row < k.height && col >= 0 && col < k.width) {
        const int id = depth_view.primitive.at<int>(row, col);
        const double z = depth_view.z_m.at<double>(row, col);
        t.visible = id >= 0 && id < n_prims && scene.primitives[id].hand_id == h.id &&
                    std::abs(z - t.position_m[2]) < kVisibleToleranceM;
      }
    }
    if (h.gesture == Gesture::kPoint) {
      const int index = static_cast<int>(Finger::kIndex);
      g.pointing_ray = PointingRay{h.geometry.tip_m[index], h.geometry.distal_direction[index]};
    }
    gt.hands.push_back(g);
  }
  return gt;
}

SynthFrame RenderFrame(const Scene& scene, const Scene& color_scene,
                       const RgbdCalibration& calibration, const DepthNoiseParams& noise,
                       uint64_t noise_seed) {
  ThrowIfInvalid(calibration.Validate(), "RenderFrame: calibration");
  SynthFrame out;
  out.depth_view = RasterizeScene(scene, calibration.depth);
  out.frame.depth = MakeDepthImage(scene, out.depth_view, calibration.depth,
                                   calibration.depth_unit_m, noise, noise_seed);
  ColorRender color =
      RenderColor(TransformScene(color_scene, calibration.depth_to_color), calibration.color);
  out.frame.color = color.color;
  out.frame.depth_unit_m = calibration.depth_unit_m;
  out.frame.calibration = calibration;
  out.hand_mask = LabelImage(scene, out.depth_view, LabelKind::kHand);
  out.person_mask = LabelImage(scene, out.depth_view, LabelKind::kPerson);
  out.hand_mask_color = color.hand_mask;
  out.person_mask_color = color.person_mask;
  out.object_mask = LabelImage(scene, out.depth_view, LabelKind::kObject);
  out.object_mask_color = color.object_mask;
  out.ground_truth = ComputeGroundTruth(scene, out.depth_view, calibration.depth);
  return out;
}

// ---- Sequences
// -----------------------------------------------------------------------------------

struct SynthSequence::Impl {
  SynthParams params;
  RgbdCalibration calibration;
  uint64_t seed = 0;
  Scene room;  // static primitives and lighting
  std::vector<PersonTrack> people;
  std::vector<HandTrack> hands;
  int64_t color_offset_us = 0;

  // The table top (BuildRoom): centre of its upper surface, rotation, half extents (x, z), and the
  // footprints (centre, radius) of the clutter standing on it.
  cv::Vec3d table_top_m{0, 0, 0};
  cv::Matx33d table_rotation = cv::Matx33d::eye();
  double table_half_x_m = 0.5, table_half_z_m = 0.35;
  std::vector<std::pair<cv::Vec3d, double>> table_clutter;
  // Three or more people (LayoutPeople): the floor footprint of everything each person can reach,
  // which the room's table and clutter must stay clear of. Empty for one or two people.
  std::vector<Footprint> person_footprints;

  void BuildRoom(SynthRng& rng, double farthest_person_z);
  void BuildPeople(SynthRng& rng);
  void LayoutPeople(SynthRng& rng);
  bool LayoutPeople(SynthRng& rng, bool with_objects);
  /// The scene at a time; `specs` (optional) receives the people as placed.
  Scene BuildScene(double time_s, std::vector<PersonSpec>* specs) const;
  void DrawHeldObjects(SynthRng& rng);
  void PlaceTableObjects(SynthRng& rng);
  static size_t SegmentAt(const HandTrack& h, double t);
  HandJoints JointsAt(const HandTrack& h, double t, Gesture* gesture, bool* in_transition) const;
};

void SynthSequence::Impl::BuildRoom(SynthRng& rng, double farthest_person_z) {
  const double camera_height = rng.Uniform(0.9, 1.4);
  double back_z = std::max(farthest_person_z + rng.Uniform(1.0, 2.0), rng.Uniform(4.0, 6.0));
  double left_x = -rng.Uniform(2.2, 3.2);
  double right_x = rng.Uniform(2.2, 3.2);
  // Three or more people: the walls stand clear of everyone's reach, with room for the table
  // behind them (below).
  const std::vector<Footprint>& crowd = person_footprints;
  for (const Footprint& f : crowd) {
    left_x = std::min(left_x, f.x_lo - 0.4);
    right_x = std::max(right_x, f.x_hi + 0.4);
    back_z = std::max(back_z, f.z_hi + 1.8);
  }
  const auto clear_of_people = [&crowd](double x, double z, double radius) {
    for (const Footprint& f : crowd)
      if (f.Overlaps(x, z, radius + 0.1)) return false;
    return true;
  };
  const double ceiling_y = camera_height - rng.Uniform(2.5, 2.9);
  const cv::Vec3f wall = Jitter({0.78f, 0.82f, 0.84f}, 0.12, rng);
  const cv::Vec3f floor =
      rng.Bernoulli(0.5) ? Jitter(kWood, 0.05, rng) : Jitter({0.4f, 0.4f, 0.42f}, 0.1, rng);
  auto& prims = room.primitives;
  prims.push_back(Primitive::Plane({0, camera_height, 0}, {0, -1, 0}).WithAlbedo(floor));
  prims.push_back(Primitive::Plane({0, ceiling_y, 0}, {0, 1, 0}).WithAlbedo(kWhite));
  prims.push_back(Primitive::Plane({0, 0, back_z}, {0, 0, -1}).WithAlbedo(wall));
  prims.push_back(Primitive::Plane({left_x, 0, 0}, {1, 0, 0}).WithAlbedo(Jitter(wall, 0.04, rng)));
  prims.push_back(
      Primitive::Plane({right_x, 0, 0}, {-1, 0, 0}).WithAlbedo(Jitter(wall, 0.04, rng)));
  // A wooden door in the back wall: a large skin-coloured surface.
  const double door_x = rng.Uniform(left_x + 0.6, right_x - 0.6);
  prims.push_back(Primitive::Box({door_x, camera_height - 1.0, back_z - 0.02}, cv::Matx33d::eye(),
                                 {0.45, 1.0, 0.03})
                      .WithAlbedo(Jitter(kWood, 0.05, rng)));
  // A table to one side, clear of the people.
  const double side = rng.Bernoulli(0.5) ? 1.0 : -1.0;
  double table_x = side * rng.Uniform(1.4, std::min(2.0, (side > 0 ? right_x : -left_x) - 0.6));
  double table_z = rng.Uniform(1.6, std::max(1.7, back_z - 1.0));
  if (!crowd.empty()) {
    // Anywhere in the room clear of the people (its legs and clutter within 0.62 m of its centre),
    // else behind them all.
    constexpr double kTableRadiusM = 0.62;
    SynthRng table_rng = SynthRng::Derive(seed, 9);
    for (int attempt = 0; attempt < 100 && !clear_of_people(table_x, table_z, kTableRadiusM);
         ++attempt) {
      table_x = table_rng.Uniform(left_x + 0.7, right_x - 0.7);
      table_z = table_rng.Uniform(1.2, back_z - 0.7);
    }
    if (!clear_of_people(table_x, table_z, kTableRadiusM)) {
      double behind = 0;
      for (const Footprint& f : crowd) behind = std::max(behind, f.z_hi);
      table_z = behind + 0.1 + kTableRadiusM + 0.05;
    }
  }
  const double table_top_y = camera_height - 0.75;
  const cv::Matx33d table_rot = Yaw(rng.Uniform(-0.3, 0.3));
  const cv::Vec3d half{0.5, 0.02, 0.35};
  table_top_m = {table_x, table_top_y - half[1], table_z};
  table_rotation = table_rot;
  table_half_x_m = half[0];
  table_half_z_m = half[2];
  const cv::Vec3f table_color = Jitter(kWood, 0.05, rng);
  prims.push_back(
      Primitive::Box({table_x, table_top_y, table_z}, table_rot, half).WithAlbedo(table_color));
  for (double lx : {-0.45, 0.45}) {
    for (double lz : {-0.3, 0.3}) {
      const cv::Vec3d leg =
          cv::Vec3d(table_x, table_top_y + 0.375, table_z) + table_rot * cv::Vec3d(lx, 0, lz);
      prims.push_back(Primitive::Box(leg, table_rot, {0.025, 0.36, 0.025}).WithAlbedo(table_color));
    }
  }
  for (int i = 0; i < params.clutter_objects; ++i) {
    const bool on_table = rng.Bernoulli(0.5);
    const double w = rng.Uniform(0.04, on_table ? 0.15 : 0.3);
    const double h = rng.Uniform(0.04, on_table ? 0.2 : 0.4);
    const double d = rng.Uniform(0.04, on_table ? 0.15 : 0.3);
    cv::Vec3d base;
    if (on_table) {
      base = cv::Vec3d(table_x, table_top_y - 0.02, table_z) +
             table_rot * cv::Vec3d(rng.Uniform(-0.4, 0.4), 0, rng.Uniform(-0.28, 0.28));
      table_clutter.emplace_back(base, 0.5 * std::hypot(w, d));
    } else {
      const double fx =
          rng.Bernoulli(0.5) ? rng.Uniform(1.0, right_x - 0.3) : rng.Uniform(left_x + 0.3, -1.0);
      base = {fx, camera_height, rng.Uniform(1.2, back_z - 0.3)};
      // Three or more people: floor clutter in anyone's way goes to the back wall instead.
      if (!clear_of_people(base[0], base[2], 0.5 * std::hypot(w, d))) base[2] = back_z - 0.3;
    }
    const cv::Matx33d rot = Yaw(rng.Uniform(-kPi, kPi));
    const cv::Vec3f material = RandomClutterMaterial(rng);
    if (rng.Bernoulli(0.5)) {
      prims.push_back(
          Primitive::Box(base - cv::Vec3d(0, 0.5 * h, 0), rot, {0.5 * w, 0.5 * h, 0.5 * d})
              .WithAlbedo(material));
    } else {
      prims.push_back(Primitive::Cylinder(base - cv::Vec3d(0, 0.5 * h, 0), rot, 0.5 * w, 0.5 * h)
                          .WithAlbedo(material));
    }
  }
  room.background_bgr = {0, 0, 0};
  Lighting& light = room.lighting;
  light.direction_to_light = {rng.Uniform(-0.6, 0.6), -1.0, -rng.Uniform(0.2, 0.9)};
  light.ambient = rng.Uniform(0.25, 0.5);
  light.brightness = rng.Uniform(0.7, 1.25);
  light.color_gain_bgr = LightColorGain(rng.Uniform(2700, 6500));
  // Keep the room's floor plane where the people stand.
  for (PersonTrack& p : people) p.spec.feet_m[1] = camera_height;
}

void SynthSequence::Impl::BuildPeople(SynthRng& rng) {
  const std::vector<Gesture> gestures = params.gestures.empty() ? AllGestures() : params.gestures;
  const double duration_s = params.frames / params.frame_rate_hz + 1.0;
  const CameraIntrinsics& k = calibration.depth;
  // Three or more people stand side by side (LayoutPeople): their raised hands stay nearer the
  // body and they sway less, so that six fit in the view.
  const bool crowd = params.people > 2 && params.pose_mode == PoseMode::kPerson;
  int next_hand_id = 1;
  for (int pi = 0; pi < params.people; ++pi) {
    PersonTrack person;
    PersonSpec& spec = person.spec;
    spec.id = pi + 1;
    spec.size_scale = rng.Uniform(0.9, 1.1);
    person.skin_tone = params.skin_tone >= 0 ? params.skin_tone : rng.Uniform();
    spec.skin_bgr = SkinAlbedo(person.skin_tone);
    spec.shirt_bgr = {static_cast<float>(rng.Uniform(0.05, 0.85)),
                      static_cast<float>(rng.Uniform(0.05, 0.85)),
                      static_cast<float>(rng.Uniform(0.05, 0.85))};
    spec.trousers_bgr = Jitter({0.3f, 0.25f, 0.2f}, 0.15, rng);
    spec.hair_bgr = Jitter({0.08f, 0.1f, 0.15f}, 0.06, rng);
    double z = rng.Uniform(params.person_min_depth_m, params.person_max_depth_m);
    double x = 0;
    if (params.people == 1) {
      x = rng.Uniform(-0.2, 0.2) * z;
    } else {
      x = (pi == 0 ? -1.0 : 1.0) * rng.Uniform(0.25, 0.4) * z;
    }
    const double hand_scale = rng.Uniform(params.hand_scale_min, params.hand_scale_max);
    std::vector<HandTrack> person_hands;
    for (int hi = 0; hi < params.hands_per_person; ++hi) {
      HandTrack h;
      h.id = next_hand_id++;
      h.person_index = pi;
      h.side = hi == 0 ? HandSide::kRight : HandSide::kLeft;
      h.scale = hand_scale;
      const double toward_left =
          h.side == HandSide::kLeft ? 1.0 : -1.0;  // the person's left is camera +x
      if (params.pose_mode == PoseMode::kPerson) {
        const double lateral = crowd ? rng.Uniform(0.06, 0.15) : rng.Uniform(0.15, 0.3);
        h.wrist_offset_m = {spec.size_scale * toward_left * lateral,
                            -spec.size_scale * rng.Uniform(1.15, 1.5), -rng.Uniform(0.2, 0.4)};
        h.roll_rad = rng.Uniform(-params.in_plane_range_deg, params.in_plane_range_deg) * kDeg;
      } else {
        const double wz = rng.Uniform(params.min_hand_depth_m, params.max_hand_depth_m);
        const double col = rng.Uniform(0.15, 0.85) * k.width;
        const double row = rng.Uniform(0.15, 0.85) * k.height;
        const cv::Point3d w = BackProject(k, col, row, wz);
        if (hi == 0) {
          z = wz + rng.Uniform(0.3, 0.45);
          x = w.x - toward_left * 0.2;
        }
        h.wrist_offset_m = {w.x - x, 0, wz - z};
        h.wrist_offset_m[1] = w.y;  // absolute for now; made relative once the floor is known
        h.roll_rad = rng.Uniform(-kPi, kPi);
      }
      h.tilt_rad = std::sqrt(rng.Uniform()) * params.out_of_plane_cone_deg * kDeg * 0.8;
      h.tilt_axis_rad = rng.Uniform(0, 2 * kPi);
      for (int a = 0; a < 3; ++a) h.path[a] = Wave::Random(crowd && a == 0 ? 0.025 : 0.1, rng);
      h.roll_wave = Wave::Random(15 * kDeg, rng);
      h.tilt_wave = Wave::Random(params.out_of_plane_cone_deg * kDeg * 0.2, rng);
      // Gesture schedule. A hand holding an object keeps a fist.
      h.holds_object = params.objects == ObjectMode::kHeld && hi == 0;
      const std::vector<Gesture> fist_only{Gesture::kFist};
      const std::vector<Gesture>& hand_gestures = h.holds_object ? fist_only : gestures;
      double t = 0;
      int previous = -1;
      const double sigma = params.joint_noise_deg * kDeg;
      while (t < duration_s) {
        int gi = rng.UniformInt(0, static_cast<int>(hand_gestures.size()) - 1);
        if (hand_gestures.size() > 1 && gi == previous)
          gi = (gi + 1 + rng.UniformInt(0, static_cast<int>(hand_gestures.size()) - 2)) %
               static_cast<int>(hand_gestures.size());
        Segment seg;
        seg.start_s = t;
        seg.gesture = hand_gestures[gi];
        seg.joints = PerturbJoints(GestureJoints(seg.gesture), sigma, rng);
        h.segments.push_back(seg);
        previous = gi;
        t += rng.Uniform(params.gesture_min_s, params.gesture_max_s);
      }
      person_hands.push_back(h);
    }
    spec.feet_m = {x, 0, z};
    person.sway = Wave::Random(crowd ? 0.015 : 0.05, rng);
    people.push_back(person);
    for (const HandTrack& h : person_hands) hands.push_back(h);
  }
}

void SynthSequence::Impl::LayoutPeople(SynthRng& rng) {
  // Held objects widen a hand's reach a lot (a book is 0.3 m across): when the slices cannot make
  // room for them, lay out the people without them (the objects may then reach into a neighbour's
  // slice).
  const SynthRng start = rng;
  if (!LayoutPeople(rng, /*with_objects=*/true)) {
    rng = start;
    if (!LayoutPeople(rng, /*with_objects=*/false)) {
      throw InvalidArgument("SynthSequence: " + std::to_string(people.size()) +
                            " people do not fit side by side in the depth camera's view even at " +
                            "4.5 m; use fewer people or a wider camera");
    }
  }
}

bool SynthSequence::Impl::LayoutPeople(SynthRng& rng, bool with_objects) {
  // Everything each person can reach: the body (hanging arms at 0.28 m), each raised hand (wrist
  // offset, its path, the hand's length, the widest object it holds, on either side), the sway.
  std::vector<PersonReach> reach;
  for (const PersonTrack& person : people) {
    const double s = person.spec.size_scale;
    const double sway_m = WaveBound(person.sway);
    PersonReach r;
    // The body with hanging arms (0.28 m to the side) and the upper arms of raised ones.
    const double body_m = kBodyHalfWidth * s + sway_m;
    r.boxes.push_back({-body_m, body_m, -0.16 * s, 0.16 * s});
    r.front_m = 0.16 * s;
    r.top_height_m = 1.66 * s;  // the head centre
    for (const HandTrack& h : hands) {
      if (h.person_index != static_cast<int>(&person - people.data())) continue;
      double object_m = 0;
      for (const HeldObject& o : with_objects ? h.held : std::vector<HeldObject>{}) {
        // Horizontal extent of the object, upright within the tilt, any yaw, plus its gap.
        const cv::Vec3d& size = o.spec.size_m;
        object_m = std::max(object_m, std::hypot(size[0], size[2]) +
                                          std::sin(kHeldTiltMaxDeg * kDeg) * size[1] + 0.02);
      }
      // The hand within its length of the wrist sideways (fingers up, rolled), the forearm behind.
      const double side_m = kHandReach * h.scale + object_m + WaveBound(h.path[0]) + sway_m;
      const double depth_m = kHandReach * h.scale + object_m + 0.5 * WaveBound(h.path[2]);
      const cv::Vec3d& w = h.wrist_offset_m;
      r.boxes.push_back({w[0] - side_m, w[0] + side_m, w[2] - depth_m, 0.16 * s});
      r.front_m = std::max(r.front_m, -w[2] + depth_m);
      // The palm centre is within a palm length of the wrist.
      r.top_height_m = std::max(r.top_height_m, -w[1] + WaveBound(h.path[1]) + 0.1 * h.scale);
    }
    reach.push_back(r);
  }

  // Each person gets their own slice of the horizontal view (in u = x / z, which a box spans from
  // its corners), left to right in id order, so nobody can touch or hide anyone else. Depths are
  // drawn in the params' range, raised where the highest joint would leave the top of the image
  // (the camera height is the room's, drawn from its own stream); when the slices do not fit, all
  // are pushed back towards 4.5 m (the Kinect v2 range) in tenths.
  const CameraIntrinsics& k = calibration.depth;
  SynthRng room_rng = SynthRng::Derive(seed, 2);
  const double camera_height = room_rng.Uniform(0.9, 1.4);  // BuildRoom's first draw
  constexpr double kMarginPx = 3;
  constexpr double kFarthestM = 4.5;
  constexpr double kMinGapU = 0.005;  // between two slices
  const double u_min = (kMarginPx - k.cx) / k.fx;
  const double u_max = (k.width - 1 - kMarginPx - k.cx) / k.fx;
  const double top_v = (k.cy - kMarginPx) / k.fy;  // tan of the angle above the axis
  const int n = static_cast<int>(people.size());
  std::vector<double> z(n);
  for (int i = 0; i < n; ++i) {
    const PersonReach& r = reach[i];
    const double above_m = r.top_height_m - camera_height;
    const double z_top = above_m > 0 ? r.front_m + above_m / top_v : 0.0;
    const double lo =
        std::min(std::max({params.person_min_depth_m, z_top, r.front_m + 0.3}), kFarthestM);
    const double hi = std::max(params.person_max_depth_m, lo);
    z[i] = rng.Uniform(lo, hi);
  }
  // Slack between slices, as fractions drawn once.
  std::vector<double> gap_weight(n + 1);
  double weight_sum = 0;
  for (double& g : gap_weight) weight_sum += (g = rng.Uniform(0.2, 1.0));
  // Places person i with the left edge of its slice at u_lo; returns its feet x and right edge.
  const auto place = [&](int i, double zi, double u_lo, double* x) {
    // The left edge grows with x: bisect for the x that puts it at u_lo.
    double a = -50, b = 50;
    for (int it = 0; it < 80; ++it) {
      const double mid = 0.5 * (a + b);
      (reach[i].SpanU(mid, zi).first < u_lo ? a : b) = mid;
    }
    *x = b;
    return reach[i].SpanU(b, zi).second;
  };
  const auto pack = [&](const std::vector<double>& zs, double slack, std::vector<double>* xs) {
    double u = u_min;
    for (int i = 0; i < n; ++i) {
      u += slack * gap_weight[i] / weight_sum + (i > 0 ? kMinGapU : 0.0);
      u = place(i, zs[i], u, &(*xs)[i]);
    }
    return u;
  };
  std::vector<double> xs(n), zs = z;
  bool fits = false;
  for (int step = 0; step <= 10 && !fits; ++step) {
    for (int i = 0; i < n; ++i) zs[i] = z[i] + 0.1 * step * std::max(0.0, kFarthestM - z[i]);
    const double used = pack(zs, 0, &xs);
    if (used > u_max) continue;
    fits = true;
    // Spread the free part of the view over the gaps; shrink it if the slices widen off-centre.
    double slack = u_max - used;
    for (int tries = 0; tries < 20 && pack(zs, slack, &xs) > u_max; ++tries) slack *= 0.8;
    if (pack(zs, slack, &xs) > u_max) pack(zs, 0, &xs);
  }
  if (!fits) return false;
  person_footprints.clear();
  for (int i = 0; i < n; ++i) {
    people[i].spec.feet_m[0] = xs[i];
    people[i].spec.feet_m[2] = zs[i];
    person_footprints.push_back(reach[i].Bounds(xs[i], zs[i]));
  }
  return true;
}

void SynthSequence::Impl::DrawHeldObjects(SynthRng& rng) {
  const std::vector<ObjectCategory> categories =
      params.object_categories.empty() ? AllObjectCategories() : params.object_categories;
  const int n = static_cast<int>(categories.size());
  for (HandTrack& h : hands) {
    if (!h.holds_object) continue;
    int previous = -1;
    for (size_t k = 0; k < h.segments.size(); ++k) {
      // Uniform over the categories, never the same twice in a row (as gestures).
      int ci = rng.UniformInt(0, n - 1);
      if (n > 1 && ci == previous) ci = (ci + 1 + rng.UniformInt(0, n - 2)) % n;
      previous = ci;
      HeldObject o;
      o.spec = RandomObjectSpec(categories[ci], rng);
      o.spec.id = h.person_index + 1;
      if (o.spec.category == ObjectCategory::kMug) {
        o.yaw_rad = rng.Uniform(-kMugHandleYawMaxDeg, kMugHandleYawMaxDeg) * kDeg;
      } else {
        o.yaw_rad = rng.Uniform(-kPi, kPi);
      }
      const double axis_angle = rng.Uniform(0, 2 * kPi);
      o.tilt_axis = {std::cos(axis_angle), 0, std::sin(axis_angle)};
      o.tilt_rad = rng.Uniform(0, kHeldTiltMaxDeg) * kDeg;
      o.gap_m = rng.Uniform(0.006, 0.014);
      o.behind_m = rng.Uniform(0.016, 0.029);
      o.lift = rng.Uniform(-0.2, 0.2);
      h.held.push_back(o);
    }
  }
}

void SynthSequence::Impl::PlaceTableObjects(SynthRng& rng) {
  const std::vector<ObjectCategory> categories =
      params.object_categories.empty() ? AllObjectCategories() : params.object_categories;
  const int count = rng.UniformInt(2, 4);
  std::vector<std::pair<cv::Vec3d, double>> placed;  // footprints (centre, radius)
  constexpr double kSpacingM = 0.01;
  for (int i = 0; i < count; ++i) {
    ObjectSpec spec = RandomObjectSpec(
        categories[rng.UniformInt(0, static_cast<int>(categories.size()) - 1)], rng);
    spec.id = static_cast<int>(placed.size()) + 1;
    const double yaw = rng.Uniform(-kPi, kPi);
    double footprint = 0.5 * std::hypot(spec.size_m[0], spec.size_m[2]);
    if (spec.category == ObjectCategory::kBook) {
      // Books lie flat: the thickness (local z) becomes the height.
      spec.rotation = table_rotation * Yaw(yaw) * AxisAngle({1, 0, 0}, 0.5 * kPi);
      footprint = 0.5 * std::hypot(spec.size_m[0], spec.size_m[1]);
    } else {
      spec.rotation = table_rotation * Yaw(yaw);
    }
    const double range_x = std::max(0.0, table_half_x_m - footprint - 0.01);
    const double range_z = std::max(0.0, table_half_z_m - footprint - 0.01);
    // Bounding-box half extent along camera y: the top is horizontal, so this is the drop from the
    // centre to the bottom.
    double half_down = 0;
    for (int a = 0; a < 3; ++a) half_down += 0.5 * std::abs(spec.rotation(1, a)) * spec.size_m[a];
    bool ok = false;
    cv::Vec3d center;
    // First clear of the clutter too, then clear of the other objects only.
    for (int attempt = 0; attempt < 200 && !ok; ++attempt) {
      const bool avoid_clutter = attempt < 100;
      center = table_top_m + table_rotation * cv::Vec3d(rng.Uniform(-range_x, range_x), 0,
                                                        rng.Uniform(-range_z, range_z));
      ok = true;
      const auto clear = [&](const std::pair<cv::Vec3d, double>& f) {
        const cv::Vec3d d = f.first - center;
        return std::hypot(d[0], d[2]) >= f.second + footprint + kSpacingM;
      };
      for (const auto& f : placed) ok = ok && clear(f);
      if (avoid_clutter)
        for (const auto& f : table_clutter) ok = ok && clear(f);
    }
    if (!ok) continue;
    center[1] = table_top_m[1] - half_down;
    spec.center_m = center;
    placed.emplace_back(center, footprint);
    AddObject(room, spec, 0);
  }
}

size_t SynthSequence::Impl::SegmentAt(const HandTrack& h, double t) {
  size_t k = 0;
  while (k + 1 < h.segments.size() && h.segments[k + 1].start_s <= t) ++k;
  return k;
}

HandJoints SynthSequence::Impl::JointsAt(const HandTrack& h, double t, Gesture* gesture,
                                         bool* in_transition) const {
  const size_t k = SegmentAt(h, t);
  const Segment& seg = h.segments[k];
  *gesture = seg.gesture;
  *in_transition = false;
  if (k > 0 && params.transition_s > 0 && t < seg.start_s + params.transition_s) {
    const Segment& prev = h.segments[k - 1];
    const double u = std::clamp((t - seg.start_s) / params.transition_s, 0.0, 1.0);
    const double smooth = u * u * (3 - 2 * u);
    *in_transition = true;
    if (smooth < 0.5) *gesture = prev.gesture;
    return BlendJoints(prev.joints, seg.joints, smooth);
  }
  return seg.joints;
}

SynthSequence::SynthSequence(const SynthParams& params, const RgbdCalibration& calibration,
                             uint64_t seed) {
  ThrowIfInvalid(params.Validate(), "SynthSequence");
  ThrowIfInvalid(calibration.Validate(), "SynthSequence: calibration");
  auto impl = std::make_shared<Impl>();
  impl->params = params;
  impl->calibration = calibration;
  impl->calibration.depth.distortion = {};
  impl->calibration.color.distortion = {};
  impl->seed = seed;
  SynthRng rng = SynthRng::Derive(seed, 1);
  impl->BuildPeople(rng);
  // Held objects have their own random stream, so drawing them before the room changes nothing;
  // a crowd's layout needs their sizes.
  if (params.objects == ObjectMode::kHeld) {
    SynthRng object_rng = SynthRng::Derive(seed, 7);
    impl->DrawHeldObjects(object_rng);
  }
  if (params.people > 2 && params.pose_mode == PoseMode::kPerson) impl->LayoutPeople(rng);
  double farthest = 0;
  for (const PersonTrack& p : impl->people) farthest = std::max(farthest, p.spec.feet_m[2]);
  SynthRng room_rng = SynthRng::Derive(seed, 2);
  impl->BuildRoom(room_rng, farthest);
  if (params.pose_mode == PoseMode::kFree) {
    // Free-mode wrists were drawn in absolute camera y; store them relative to the floor.
    for (HandTrack& h : impl->hands)
      h.wrist_offset_m[1] -= impl->people[h.person_index].spec.feet_m[1];
  }
  if (params.objects == ObjectMode::kTable) {
    SynthRng object_rng = SynthRng::Derive(seed, 8);
    impl->PlaceTableObjects(object_rng);
  }
  SynthRng time_rng = SynthRng::Derive(seed, 3);
  impl->color_offset_us = static_cast<int64_t>(
      std::llround(time_rng.Uniform(-1.0, 1.0) * static_cast<double>(params.color_offset_max_us)));
  impl_ = impl;
}

int SynthSequence::size() const { return impl_->params.frames; }
const RgbdCalibration& SynthSequence::calibration() const { return impl_->calibration; }

int64_t SynthSequence::DepthTimestampUs(int index) const {
  const double interval_us = 1e6 / impl_->params.frame_rate_hz;
  SynthRng rng = SynthRng::Derive(impl_->seed, 4, static_cast<uint64_t>(index));
  const double jitter =
      rng.Uniform(-1.0, 1.0) * static_cast<double>(impl_->params.timestamp_jitter_us);
  // Start one interval in so that jitter never makes a timestamp negative.
  return static_cast<int64_t>(std::llround((index + 1) * interval_us + jitter));
}

int64_t SynthSequence::ColorTimestampUs(int index) const {
  const double interval_us = 1e6 / impl_->params.frame_rate_hz;
  SynthRng rng = SynthRng::Derive(impl_->seed, 5, static_cast<uint64_t>(index));
  const double jitter =
      rng.Uniform(-1.0, 1.0) * static_cast<double>(impl_->params.timestamp_jitter_us);
  return static_cast<int64_t>(std::llround((index + 1) * interval_us + jitter)) +
         impl_->color_offset_us;
}

Scene SynthSequence::SceneAt(double time_s) const { return impl_->BuildScene(time_s, nullptr); }

Scene SynthSequence::Impl::BuildScene(double time_s, std::vector<PersonSpec>* placed) const {
  const Impl& m = *this;
  const bool moving = m.params.motion == MotionMode::kPath;
  Scene scene = m.room;
  std::vector<PersonSpec> specs;
  for (const PersonTrack& p : m.people) {
    PersonSpec spec = p.spec;
    if (moving) spec.feet_m[0] += p.sway.At(time_s);
    specs.push_back(spec);
  }
  for (const HandTrack& h : m.hands) {
    const PersonTrack& person = m.people[h.person_index];
    const PersonSpec& spec = specs[h.person_index];
    HandPlacement placement;
    placement.side = h.side;
    placement.scale = h.scale;
    placement.wrist_m = spec.feet_m + h.wrist_offset_m;
    double roll = h.roll_rad;
    double tilt = h.tilt_rad;
    if (moving) {
      for (int a = 0; a < 3; ++a)
        placement.wrist_m[a] += h.path[a].At(time_s) * (a == 2 ? 0.5 : 1.0);
      roll += h.roll_wave.At(time_s);
      tilt = std::clamp(tilt + h.tilt_wave.At(time_s), 0.0, m.params.out_of_plane_cone_deg * kDeg);
    }
    const cv::Vec3d tilt_axis(std::cos(h.tilt_axis_rad), std::sin(h.tilt_axis_rad), 0);
    placement.rotation =
        AxisAngle(tilt_axis, tilt) * AxisAngle({0, 0, 1}, roll) * PalmTowardCameraRotation();
    SceneHand hand;
    hand.id = h.id;
    hand.person_id = spec.id;
    hand.side = h.side;
    const HandJoints joints = m.JointsAt(h, time_s, &hand.gesture, &hand.in_transition);
    hand.geometry = PoseHand(joints, placement, m.params.hand_dimensions);
    scene.AddHand(hand, person.spec.skin_bgr);
    specs[h.person_index].raised_hands[h.side == HandSide::kLeft ? 0 : 1] = hand.geometry;
  }
  for (const PersonSpec& spec : specs) AddPerson(scene, spec);
  // Held objects go in once the arms and bodies they must not cut into are there.
  for (size_t hi = 0; hi < m.hands.size(); ++hi) {
    const HandTrack& h = m.hands[hi];
    if (!h.holds_object) continue;
    const SceneHand& hand = scene.hands[hi];
    std::vector<const Primitive*> obstacles;
    for (const Primitive& p : scene.primitives) {
      if (p.person_id > 0 && p.hand_id != h.id) obstacles.push_back(&p);
    }
    const HeldObject& held = h.held[Impl::SegmentAt(h, time_s)];
    AddObject(scene, PlaceHeldObject(held, hand.geometry, h.side, obstacles), h.id);
  }
  if (placed) *placed = std::move(specs);
  return scene;
}

SynthFrame SynthSequence::Render(int index) const {
  if (index < 0 || index >= size()) {
    throw InvalidArgument("SynthSequence::Render: index " + std::to_string(index) +
                          " out of range [0, " + std::to_string(size()) + ")");
  }
  const int64_t depth_us = DepthTimestampUs(index);
  const int64_t color_us = ColorTimestampUs(index);
  std::vector<PersonSpec> specs;  // the people as placed at the depth timestamp
  const Scene scene = impl_->BuildScene(static_cast<double>(depth_us) * 1e-6, &specs);
  const Scene color_scene = SceneAt(static_cast<double>(color_us) * 1e-6);
  const uint64_t noise_seed = SynthRng::Derive(impl_->seed, 6, static_cast<uint64_t>(index)).Bits();
  SynthFrame out =
      RenderFrame(scene, color_scene, impl_->calibration, impl_->params.noise, noise_seed);
  out.frame.timestamp_us = depth_us;
  out.frame.color_timestamp_us = color_us;
  out.frame.index = index;
  out.ground_truth.frame = index;
  out.ground_truth.timestamp_us = depth_us;
  out.ground_truth.color_timestamp_us = color_us;
  for (size_t i = 0; i < specs.size(); ++i) {
    out.ground_truth.people.push_back(ComputePersonGroundTruth(
        specs[i], impl_->people[i].skin_tone, out.person_mask, impl_->calibration.depth));
  }
  return out;
}

}  // namespace rgbdhand
