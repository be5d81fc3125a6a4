// Tests of the synthetic objects (issue 9): the six categories' geometry, sizes and colours, their
// masks, objects held in a fist and standing on the table, their ground truth and its JSON, and
// the CLI.

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "rgbdhand/error.h"
#include "rgbdhand/ground_truth_io.h"
#include "rgbdhand/recording.h"
#include "rgbdhand/synth.h"
#include "rgbdhand/synth_objects.h"
#include "support/cli_runner.h"
#include "support/temp_dir.h"

namespace rgbdhand {
namespace {

namespace fs = std::filesystem;
constexpr double kPi = 3.14159265358979323846;

RgbdCalibration SmallCalibration() {
  RgbdCalibration c = PresetCalibration(CameraPreset::kKinectV2);
  c.color = ScaleIntrinsics(c.color, {240, 135});
  return c;
}

/// Points on a bounded convex solid's surface (rays from outside towards its centre), found with
/// the public ray intersector, independently of the code under test.
std::vector<cv::Vec3d> SurfacePoints(const Primitive& p, int count = 160) {
  std::vector<cv::Vec3d> out;
  const auto sphere = p.BoundingSphere();
  if (!sphere) return out;
  const double golden = kPi * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < count; ++i) {
    const double y = 1.0 - 2.0 * (i + 0.5) / count;
    const double r = std::sqrt(1.0 - y * y);
    const cv::Vec3d d(r * std::cos(golden * i), y, r * std::sin(golden * i));
    const cv::Vec3d origin = sphere->first + (3 * sphere->second + 0.05) * d;
    if (const auto t = IntersectRay(p, origin, -d)) out.push_back(origin - *t * d);
  }
  return out;
}

std::vector<const Primitive*> PrimitivesOfObject(const Scene& s, int id) {
  std::vector<const Primitive*> out;
  for (const Primitive& p : s.primitives)
    if (p.object_id == id) out.push_back(&p);
  return out;
}

double MinSignedDistance(const std::vector<const Primitive*>& solids, const cv::Vec3d& q) {
  double d = 1e9;
  for (const Primitive* p : solids) d = std::min(d, SignedDistance(*p, q));
  return d;
}

/// Smallest signed distance between two sets of solids, sampled both ways (< 0: they intersect).
double Separation(const std::vector<const Primitive*>& a, const std::vector<const Primitive*>& b) {
  double d = 1e9;
  for (const Primitive* p : a)
    for (const cv::Vec3d& q : SurfacePoints(*p)) d = std::min(d, MinSignedDistance(b, q));
  for (const Primitive* p : b)
    for (const cv::Vec3d& q : SurfacePoints(*p)) d = std::min(d, MinSignedDistance(a, q));
  return d;
}

/// HSV hue and saturation (0..1) of a BGR colour.
void Hsv(const cv::Vec3f& bgr, double* hue, double* sat) {
  cv::Mat m(1, 1, CV_32FC3, cv::Scalar(bgr[0], bgr[1], bgr[2]));
  cv::Mat hsv;
  cv::cvtColor(m, hsv, cv::COLOR_BGR2HSV);  // H in degrees for float input
  const cv::Vec3f v = hsv.at<cv::Vec3f>(0, 0);
  *hue = v[0] / 360.0;
  *sat = v[1];
}

// ---- Geometry, sizes, colours, masks ------------------------------------------------------------

TEST(SynthObjects, EveryCategoryRendersAMaskCarriedOnlyByItsOwnPrimitives) {
  const RgbdCalibration cal = SmallCalibration();
  SynthRng rng(5);
  for (ObjectCategory category : AllObjectCategories()) {
    SCOPED_TRACE(ToString(category));
    Scene s;
    s.primitives.push_back(
        Primitive::Plane({0, 0, 2.0}, {0, 0, -1}).WithAlbedo({0.4f, 0.4f, 0.4f}));
    ObjectSpec spec = RandomObjectSpec(category, rng);
    spec.id = 9;
    spec.center_m = {0.02, 0.01, 0.9};
    spec.rotation = AxisAngle({0, 1, 0}, 0.4) * AxisAngle({1, 0, 0}, -0.3);
    AddObject(s, spec);
    ASSERT_EQ(s.objects.size(), 1u);
    EXPECT_EQ(s.objects[0].hand_id, 0);
    const SynthFrame f = RenderFrame(s, s, cal, NoDepthNoise(), 1);
    ASSERT_EQ(f.object_mask.type(), CV_8UC1);
    ASSERT_EQ(f.object_mask.size(), f.frame.depth.size());
    ASSERT_EQ(f.object_mask_color.size(), f.frame.color.size());
    const int area = cv::countNonZero(f.object_mask);
    EXPECT_GT(area, 200);
    EXPECT_EQ(cv::countNonZero(f.object_mask == 9), area) << "only the object's id appears";
    EXPECT_GT(cv::countNonZero(f.object_mask_color == 9), 50);
    EXPECT_EQ(cv::countNonZero(f.hand_mask), 0);
    // Every pixel of the mask hits a primitive of this object, every other pixel does not.
    for (int row = 0; row < f.object_mask.rows; ++row) {
      for (int col = 0; col < f.object_mask.cols; ++col) {
        const int i = f.depth_view.primitive.at<int>(row, col);
        const bool on_object = i >= 0 && s.primitives[i].object_id == 9;
        ASSERT_EQ(on_object, f.object_mask.at<uchar>(row, col) == 9) << row << "," << col;
      }
    }
    // The object's primitives (and only they) carry its id, unlabelled as hand or person; all
    // lie inside the bounding box `size_m`, and fill it.
    const std::vector<const Primitive*> parts = PrimitivesOfObject(s, 9);
    EXPECT_EQ(parts.size(), s.primitives.size() - 1);
    EXPECT_EQ(s.primitives[0].object_id, 0);
    EXPECT_EQ(parts.size(), ObjectPrimitives(spec).size());
    cv::Vec3d lo(1e9, 1e9, 1e9), hi(-1e9, -1e9, -1e9);
    for (const Primitive* p : parts) {
      EXPECT_EQ(p->hand_id, 0);
      EXPECT_EQ(p->person_id, 0);
      for (const cv::Vec3d& q : SurfacePoints(*p, 400)) {
        const cv::Vec3d local = spec.rotation.t() * (q - spec.center_m);
        for (int a = 0; a < 3; ++a) {
          lo[a] = std::min(lo[a], local[a]);
          hi[a] = std::max(hi[a], local[a]);
        }
      }
    }
    for (int a = 0; a < 3; ++a) {
      EXPECT_GE(lo[a], -0.5 * spec.size_m[a] - 1e-4) << "axis " << a;
      EXPECT_LE(hi[a], 0.5 * spec.size_m[a] + 1e-4) << "axis " << a;
      EXPECT_GT(hi[a] - lo[a], 0.93 * spec.size_m[a]) << "axis " << a << ": box not tight";
    }
    // A mug's handle reaches out along local +x only.
    if (category == ObjectCategory::kMug) {
      const double body_r = 0.5 * spec.size_m[2];
      EXPECT_GT(hi[0] - (lo[0] + body_r), body_r + 0.029);
    }
  }
}

TEST(SynthObjects, TransformSceneMovesObjectsWithTheirPrimitives) {
  SynthRng rng(2);
  Scene s;
  ObjectSpec spec = RandomObjectSpec(ObjectCategory::kBottle, rng);
  spec.id = 5;
  spec.center_m = {0.1, 0.2, 1.3};
  AddObject(s, spec, 7);
  Extrinsics e;
  e.rotation = AxisAngle({0.2, 1, 0.1}, 0.3);
  e.translation_m = {-0.05, 0.01, 0.02};
  const Scene t = TransformScene(s, e);
  ASSERT_EQ(t.objects.size(), 1u);
  EXPECT_EQ(t.objects[0].hand_id, 7);
  EXPECT_LT(cv::norm(t.objects[0].spec.center_m - (e.rotation * spec.center_m + e.translation_m)),
            1e-12);
  EXPECT_LT(cv::norm(t.objects[0].spec.rotation - e.rotation * spec.rotation), 1e-12);
  const std::vector<Primitive> rebuilt = ObjectPrimitives(t.objects[0].spec);
  ASSERT_EQ(rebuilt.size(), t.primitives.size());
  for (size_t i = 0; i < rebuilt.size(); ++i) {
    EXPECT_EQ(t.primitives[i].object_id, 5);
    EXPECT_LT(cv::norm(rebuilt[i].center_m - t.primitives[i].center_m), 1e-12);
  }
}

TEST(SynthObjects, CategorySizesStayInTheirRangesAndAreSeparable) {
  SynthRng rng(11);
  double cup_max_height = 0, bottle_min_height = 1, box_min_side = 1, book_max_thickness = 0;
  for (int i = 0; i < 300; ++i) {
    for (ObjectCategory c : AllObjectCategories()) {
      const ObjectSpec o = RandomObjectSpec(c, rng);
      EXPECT_TRUE(o.Validate().empty());
      const cv::Vec3d& s = o.size_m;
      const auto in = [](double v, double lo, double hi) {
        return v >= lo - 1e-12 && v <= hi + 1e-12;
      };
      switch (c) {
        case ObjectCategory::kCup:
          EXPECT_TRUE(in(s[0], 0.07, 0.09) && in(s[1], 0.08, 0.11) && s[0] == s[2]) << s;
          cup_max_height = std::max(cup_max_height, s[1]);
          break;
        case ObjectCategory::kMug:
          EXPECT_TRUE(in(s[2], 0.08, 0.10) && in(s[1], 0.085, 0.105)) << s;
          EXPECT_TRUE(in(s[0] - s[2], 0.03, 0.04)) << "handle reach " << s;
          break;
        case ObjectCategory::kBox: {
          const double mn = std::min({s[0], s[1], s[2]}), mx = std::max({s[0], s[1], s[2]});
          EXPECT_TRUE(in(mn, 0.08, 0.16) && in(mx, 0.08, 0.16) && mn >= 0.5 * mx) << s;
          box_min_side = std::min(box_min_side, mn);
          break;
        }
        case ObjectCategory::kBook:
          EXPECT_TRUE(in(s[0], 0.15, 0.24) && in(s[1], 0.20, 0.28) && in(s[2], 0.02, 0.04)) << s;
          book_max_thickness = std::max(book_max_thickness, s[2]);
          break;
        case ObjectCategory::kBottle:
          EXPECT_TRUE(in(s[0], 0.06, 0.09) && s[0] == s[2]) << s;
          bottle_min_height = std::min(bottle_min_height, s[1]);
          break;
        case ObjectCategory::kBowl:
          EXPECT_TRUE(in(s[0], 0.14, 0.20) && in(s[1], 0.07, 0.10) && s[0] > 1.4 * s[1]) << s;
          break;
      }
      double hue = 0, sat = 0;
      Hsv(o.albedo_bgr, &hue, &sat);
      EXPECT_FALSE(sat > 0.25 && hue <= 0.15) << "skin-like colour " << o.albedo_bgr;
    }
  }
  EXPECT_LT(book_max_thickness, box_min_side) << "a book is thinner than any box side";
  EXPECT_GT(bottle_min_height, cup_max_height) << "a bottle is taller than any cup";
  // The published ranges agree with the draws.
  const ObjectSizeRange bottle = ObjectSizeRangeOf(ObjectCategory::kBottle);
  const ObjectSizeRange cup = ObjectSizeRangeOf(ObjectCategory::kCup);
  EXPECT_GT(bottle.min_size_m[1], cup.max_size_m[1]);
}

// ---- Held objects
// ---------------------------------------------------------------------------------

SynthParams HeldParams() {
  SynthParams p;
  p.frames = 60;
  p.people = 2;
  p.hands_per_person = 2;
  p.noise = NoDepthNoise();
  p.objects = ObjectMode::kHeld;
  p.gestures = {Gesture::kOpen, Gesture::kPoint};
  p.clutter_objects = 2;
  return p;
}

/// Nearest z of solids: surface samples, plus the corners of boxes and the rims of cylinders,
/// where the nearest point of a turned box or cylinder lies.
double NearestZ(const std::vector<const Primitive*>& solids) {
  double z = 1e9;
  for (const Primitive* p : solids) {
    for (const cv::Vec3d& q : SurfacePoints(*p, 400)) z = std::min(z, q[2]);
    if (p->shape == PrimitiveShape::kBox) {
      for (int i = 0; i < 8; ++i) {
        const cv::Vec3d corner((i & 1) ? p->size_m[0] : -p->size_m[0],
                               (i & 2) ? p->size_m[1] : -p->size_m[1],
                               (i & 4) ? p->size_m[2] : -p->size_m[2]);
        z = std::min(z, (p->center_m + p->rotation * corner)[2]);
      }
    } else if (p->shape == PrimitiveShape::kCylinder) {
      for (int i = 0; i < 360; ++i) {
        for (double end : {-1.0, 1.0}) {
          const cv::Vec3d rim(p->radius_m * std::cos(i * kPi / 180), end * p->half_height_m,
                              p->radius_m * std::sin(i * kPi / 180));
          z = std::min(z, (p->center_m + p->rotation * rim)[2]);
        }
      }
    }
  }
  return z;
}

TEST(SynthObjects, HeldObjectTouchesTheFistFromBehindWithoutCuttingIntoTheHand) {
  SynthParams params = HeldParams();
  params.hands_per_person = 1;
  const RgbdCalibration cal = SmallCalibration();
  const SynthSequence seq(params, cal, 21);
  int checks = 0, in_view = 0, touching = 0, behind = 0, clear = 0, body_clear = 0;
  for (int i = 0; i < seq.size(); ++i) {
    // The depth camera's masks, without the colour image and the noise (for speed).
    const Scene scene = seq.SceneAt(static_cast<double>(seq.DepthTimestampUs(i)) * 1e-6);
    const RenderedView view = RasterizeScene(scene, cal.depth);
    const cv::Mat hand_mask = LabelImage(scene, view, LabelKind::kHand);
    const cv::Mat object_mask = LabelImage(scene, view, LabelKind::kObject);
    ASSERT_EQ(scene.objects.size(), 2u);
    for (const SceneObject& o : scene.objects) {
      ++checks;
      const auto hand = std::find_if(scene.hands.begin(), scene.hands.end(),
                                     [&](const SceneHand& h) { return h.id == o.hand_id; });
      ASSERT_NE(hand, scene.hands.end()) << "held by a hand of the scene";
      EXPECT_EQ(hand->side, HandSide::kRight);
      EXPECT_EQ(hand->gesture, Gesture::kFist);
      std::vector<const Primitive*> hand_parts;
      for (const Primitive& p : hand->geometry.parts) hand_parts.push_back(&p);
      const std::vector<const Primitive*> object_parts = PrimitivesOfObject(scene, o.spec.id);
      // Behind: its nearest surface is 1.5-3 cm behind the fist's nearest point along z.
      const double hand_near = NearestZ(hand_parts);
      const double gap_z = NearestZ(object_parts) - hand_near;
      if (gap_z > 0.014 && gap_z < 0.031) ++behind;
      // No part of the hand intersects the object, and the object is not far from the hand.
      const double separation = Separation(object_parts, hand_parts);
      if (separation > 0 && separation < 0.02) ++clear;
      // Nor do the person's arms and body (or other hand).
      std::vector<const Primitive*> body;
      for (const Primitive& q : scene.primitives)
        if (q.person_id == hand->person_id && q.hand_id != hand->id) body.push_back(&q);
      if (Separation(object_parts, body) > 0) ++body_clear;
      // Touching: the hand mask grown by 1.6 cm (at the hand's depth) meets the object mask (when
      // the hand is in view).
      if (cv::countNonZero(hand_mask == hand->id) < 100) continue;
      ++in_view;
      const int grow_px = static_cast<int>(std::ceil(cal.depth.fx * 0.016 / hand_near));
      cv::Mat grown;
      cv::dilate(hand_mask == hand->id, grown,
                 cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * grow_px + 1, 2 * grow_px + 1}));
      if (cv::countNonZero(grown & (object_mask == o.spec.id)) > 0) ++touching;
    }
  }
  EXPECT_GE(in_view, 0.8 * checks) << in_view << " of " << checks;
  EXPECT_GE(touching, 0.95 * in_view) << touching << " of " << in_view;
  EXPECT_GE(behind, 0.95 * checks) << behind << " of " << checks;
  EXPECT_GE(clear, 0.95 * checks) << clear << " of " << checks;
  EXPECT_GE(body_clear, 0.95 * checks) << body_clear << " of " << checks;
}

TEST(SynthObjects, HeldHandKeepsAFistAndItsObjectChangesAcrossSegments) {
  SynthParams p = HeldParams();
  p.frames = 150;
  p.gesture_min_s = 0.4;
  p.gesture_max_s = 0.6;
  p.transition_s = 0.1;
  p.people = 1;
  const SynthSequence seq(p, SmallCalibration(), 4);
  std::set<ObjectCategory> seen;
  std::set<Gesture> left_gestures;
  int changes = 0;
  std::optional<ObjectCategory> last;
  for (double t = 0; t < 5.0; t += 0.05) {
    const Scene s = seq.SceneAt(t);
    ASSERT_EQ(s.objects.size(), 1u);
    ASSERT_EQ(s.hands.size(), 2u);
    for (const SceneHand& h : s.hands) {
      if (h.side == HandSide::kRight) {
        EXPECT_EQ(h.gesture, Gesture::kFist);
        EXPECT_EQ(s.objects[0].hand_id, h.id);
      } else {
        left_gestures.insert(h.gesture);
      }
    }
    const ObjectCategory c = s.objects[0].spec.category;
    if (last && *last != c) ++changes;
    last = c;
    seen.insert(c);
  }
  EXPECT_GE(seen.size(), 3u) << "a new object at every segment";
  EXPECT_GE(changes, 5);
  EXPECT_EQ(left_gestures, (std::set<Gesture>{Gesture::kOpen, Gesture::kPoint}))
      << "the other hand keeps its normal gestures";
  // Only the requested categories.
  p.object_categories = {ObjectCategory::kMug, ObjectCategory::kBook};
  const SynthSequence two(p, SmallCalibration(), 4);
  std::set<ObjectCategory> seen2;
  for (double t = 0; t < 5.0; t += 0.1) seen2.insert(two.SceneAt(t).objects.at(0).spec.category);
  EXPECT_EQ(seen2, (std::set<ObjectCategory>{ObjectCategory::kMug, ObjectCategory::kBook}));
}

TEST(SynthObjects, HeldMugHandlePointsAwayFromTheHand) {
  SynthParams p = HeldParams();
  p.people = 1;
  p.hands_per_person = 1;
  p.object_categories = {ObjectCategory::kMug};
  const SynthSequence seq(p, SmallCalibration(), 8);
  for (double t = 0; t < 2.0; t += 0.25) {
    const Scene s = seq.SceneAt(t);
    const ObjectSpec& mug = s.objects.at(0).spec;
    const cv::Vec3d away = mug.center_m - s.hands.at(0).geometry.palm_center_m;
    const cv::Vec3d handle = mug.rotation * cv::Vec3d(1, 0, 0);
    // Within 60 degrees (plus the 15 degree tilt) of the image-horizontal direction away from
    // the hand.
    const double sign = away[0] > 0 ? 1 : -1;
    EXPECT_GT(sign * handle[0], std::cos((60 + 15) * kPi / 180) - 1e-9) << t;
  }
}

// ---- Table objects
// ---------------------------------------------------------------------------------

TEST(SynthObjects, TableObjectsStandOnTheTableTopApartAndStay) {
  for (uint64_t seed : {1u, 2u, 3u, 4u, 5u, 6u}) {
    SCOPED_TRACE(seed);
    SynthParams p;
    p.frames = 30;
    p.objects = ObjectMode::kTable;
    p.noise = NoDepthNoise();
    const SynthSequence seq(p, SmallCalibration(), seed);
    const Scene s = seq.SceneAt(0.1);
    ASSERT_GE(s.objects.size(), 2u);
    ASSERT_LE(s.objects.size(), 4u);
    const Primitive* table = nullptr;
    for (const Primitive& q : s.primitives) {
      if (q.shape == PrimitiveShape::kBox &&
          cv::norm(q.size_m - cv::Vec3d(0.5, 0.02, 0.35)) < 1e-12)
        table = &q;
    }
    ASSERT_NE(table, nullptr);
    const double top_y = table->center_m[1] - 0.02;
    std::set<int> ids;
    for (const SceneObject& o : s.objects) {
      EXPECT_EQ(o.hand_id, 0) << "standing, not held";
      EXPECT_TRUE(ids.insert(o.spec.id).second) << "ids are unique";
      double bottom = -1e9;
      for (const Primitive* q : PrimitivesOfObject(s, o.spec.id))
        for (const cv::Vec3d& pt : SurfacePoints(*q, 400)) bottom = std::max(bottom, pt[1]);
      EXPECT_NEAR(bottom, top_y, 0.01) << ToString(o.spec.category);
      EXPECT_LE(bottom, top_y + 1e-3) << "does not sink into the table";
      const cv::Vec3d local = table->rotation.t() * (o.spec.center_m - table->center_m);
      EXPECT_LT(std::abs(local[0]), 0.5);
      EXPECT_LT(std::abs(local[2]), 0.35);
    }
    for (size_t a = 0; a < s.objects.size(); ++a) {
      for (size_t b = a + 1; b < s.objects.size(); ++b) {
        EXPECT_GT(Separation(PrimitivesOfObject(s, s.objects[a].spec.id),
                             PrimitivesOfObject(s, s.objects[b].spec.id)),
                  0);
      }
    }
    const Scene later = seq.SceneAt(0.9);
    ASSERT_EQ(later.objects.size(), s.objects.size());
    for (size_t i = 0; i < s.objects.size(); ++i)
      EXPECT_EQ(later.objects[i].spec.center_m, s.objects[i].spec.center_m) << "persistent";
  }
}

// ---- Ground truth
// --------------------------------------------------------------------------------

TEST(SynthObjects, GroundTruthCentreProjectsAndDistanceIsTheNorm) {
  SynthParams p = HeldParams();
  p.frames = 3;
  const RgbdCalibration cal = SmallCalibration();
  const SynthSequence seq(p, cal, 3);
  const SynthFrame f = seq.Render(1);
  const Scene s = seq.SceneAt(static_cast<double>(f.frame.timestamp_us) * 1e-6);
  ASSERT_EQ(f.ground_truth.objects.size(), s.objects.size());
  for (size_t i = 0; i < s.objects.size(); ++i) {
    const ObjectGroundTruth& g = f.ground_truth.objects[i];
    const ObjectSpec& o = s.objects[i].spec;
    EXPECT_EQ(g.id, o.id);
    EXPECT_EQ(g.category, o.category);
    EXPECT_EQ(g.hand_id, s.objects[i].hand_id);
    EXPECT_GT(g.hand_id, 0);
    EXPECT_LT(cv::norm(g.center_m - o.center_m), 1e-12);
    EXPECT_EQ(g.size_m, o.size_m);
    const double col = cal.depth.fx * g.center_m[0] / g.center_m[2] + cal.depth.cx;
    const double row = cal.depth.fy * g.center_m[1] / g.center_m[2] + cal.depth.cy;
    EXPECT_NEAR(g.center_px.col, col, 1e-9);
    EXPECT_NEAR(g.center_px.row, row, 1e-9);
    EXPECT_NEAR(g.distance_m, std::sqrt(g.center_m.dot(g.center_m)), 1e-12);
    EXPECT_EQ(g.mask_area_px, cv::countNonZero(f.object_mask == g.id));
    EXPECT_GT(g.mask_area_px, 0);
  }
}

TEST(SynthObjects, GroundTruthJsonRoundTripsObjectsAndOldLinesStillRead) {
  FrameGroundTruth gt;
  gt.frame = 4;
  gt.object_mask = "object_masks/000004.png";
  gt.object_mask_color = "object_masks_color/000004.png";
  ObjectGroundTruth o;
  o.id = 2;
  o.category = ObjectCategory::kBottle;
  o.hand_id = 1;
  o.center_m = {0.1234567, -0.2, 1.5};
  o.center_px = {120.5, 301.25};
  o.distance_m = 1.52;
  o.size_m = {0.07, 0.25, 0.07};
  o.mask_area_px = 345;
  gt.objects.push_back(o);
  o.id = 3;
  o.category = ObjectCategory::kBowl;
  o.hand_id = 0;
  gt.objects.push_back(o);
  const std::string line = GroundTruthToJson(gt);
  EXPECT_NE(line.find("\"category\":\"bottle\""), std::string::npos) << line;
  const FrameGroundTruth back = GroundTruthFromJson(line);
  EXPECT_EQ(back.object_mask, gt.object_mask);
  EXPECT_EQ(back.object_mask_color, gt.object_mask_color);
  ASSERT_EQ(back.objects.size(), 2u);
  EXPECT_EQ(back.objects[0].id, 2);
  EXPECT_EQ(back.objects[0].category, ObjectCategory::kBottle);
  EXPECT_EQ(back.objects[0].hand_id, 1);
  EXPECT_NEAR(back.objects[0].center_m[0], 0.123457, 1e-12);
  EXPECT_NEAR(back.objects[0].center_px.col, 301.25, 1e-12);
  EXPECT_DOUBLE_EQ(back.objects[0].distance_m, 1.52);
  EXPECT_EQ(back.objects[0].size_m, o.size_m);
  EXPECT_EQ(back.objects[0].mask_area_px, 345);
  EXPECT_EQ(back.objects[1].category, ObjectCategory::kBowl);
  EXPECT_EQ(GroundTruthToJson(back), line) << "stable";

  // Without objects nothing is written, and a line from before objects existed still reads.
  const std::string plain = GroundTruthToJson(FrameGroundTruth{});
  EXPECT_EQ(plain.find("object"), std::string::npos) << plain;
  const std::string old =
      R"({"color_timestamp_us":36826,"frame":0,"hand_mask":"hand_masks/000000.png",)"
      R"("hand_mask_color":"hand_masks_color/000000.png","hands":[],"people":[],)"
      R"("person_mask":"person_masks/000000.png","person_mask_color":"person_masks_color/000000.png",)"
      R"("timestamp_us":32870})";
  const FrameGroundTruth old_gt = GroundTruthFromJson(old);
  EXPECT_TRUE(old_gt.objects.empty());
  EXPECT_TRUE(old_gt.object_mask.empty());
  EXPECT_EQ(old_gt.timestamp_us, 32870);

  // Present fields are strict.
  const auto mutate = [&](const std::string& from, const std::string& to) {
    std::string s = line;
    const size_t at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    s.replace(at, from.size(), to);
    return s;
  };
  EXPECT_THROW(GroundTruthFromJson(mutate("\"bottle\"", "\"plate\"")), InvalidArgument);
  EXPECT_THROW(GroundTruthFromJson(mutate("\"mask_area_px\":345", "\"mask_area_px\":3.5")),
               InvalidArgument);
  EXPECT_THROW(GroundTruthFromJson(mutate("\"hand_id\":1", "\"hand_id\":\"one\"")),
               InvalidArgument);
  EXPECT_THROW(GroundTruthFromJson(mutate("\"objects\":[", "\"objects\":{\"x\":[")),
               InvalidArgument);
  EXPECT_THROW(GroundTruthFromJson(mutate("\"size_m\":[0.07,0.25,0.07]", "\"size_m\":[0.07]")),
               InvalidArgument);
  EXPECT_THROW(GroundTruthFromJson(mutate("\"object_mask\":\"", "\"object_mask\":7,\"x\":\"")),
               InvalidArgument);
  try {
    GroundTruthFromJson(mutate("\"id\":2,", ""));
    ADD_FAILURE() << "missing id accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("objects[0]"), std::string::npos) << e.what();
  }
}

TEST(SynthObjects, SameSeedGivesTheSameFrames) {
  SynthParams p = HeldParams();
  p.frames = 4;
  p.people = 1;
  const SynthSequence a(p, SmallCalibration(), 99);
  const SynthSequence b(p, SmallCalibration(), 99);
  const SynthFrame a3 = a.Render(3);
  b.Render(1);
  const SynthFrame b3 = b.Render(3);
  EXPECT_EQ(cv::norm(a3.frame.depth, b3.frame.depth, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(a3.frame.color, b3.frame.color, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(a3.object_mask, b3.object_mask, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(a3.object_mask_color, b3.object_mask_color, cv::NORM_INF), 0);
  EXPECT_EQ(GroundTruthToJson(a3.ground_truth), GroundTruthToJson(b3.ground_truth));
  p.objects = ObjectMode::kTable;
  const SynthSequence c(p, SmallCalibration(), 99);
  const SynthSequence d(p, SmallCalibration(), 99);
  EXPECT_EQ(GroundTruthToJson(c.Render(2).ground_truth),
            GroundTruthToJson(d.Render(2).ground_truth));
  // Objects do not disturb sequences without them: the same people and room.
  SynthParams none = p;
  none.objects = ObjectMode::kNone;
  const SynthFrame plain = SynthSequence(none, SmallCalibration(), 99).Render(2);
  const SynthFrame table = c.Render(2);
  EXPECT_EQ(cv::countNonZero(plain.object_mask), 0);
  EXPECT_TRUE(plain.ground_truth.objects.empty());
  EXPECT_EQ(cv::norm(plain.hand_mask, table.hand_mask, cv::NORM_INF), 0);
}

// ---- Names and contracts
// ---------------------------------------------------------------------------

TEST(SynthObjects, ParseObjectCategoriesAndModesRejectUnknownNames) {
  EXPECT_EQ(ParseObjectCategories("cup,mug"),
            (std::vector<ObjectCategory>{ObjectCategory::kCup, ObjectCategory::kMug}));
  EXPECT_TRUE(ParseObjectCategories("").empty());
  try {
    ParseObjectCategories("cup,plate");
    ADD_FAILURE() << "plate accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("plate"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ParseObjectCategories("Cup"), InvalidArgument);
  for (ObjectMode m : {ObjectMode::kNone, ObjectMode::kHeld, ObjectMode::kTable})
    EXPECT_EQ(ObjectModeFromString(ToString(m)), m);
  EXPECT_EQ(ToString(ObjectMode::kHeld), "held");
  EXPECT_FALSE(ObjectModeFromString("flying").has_value());
}

TEST(SynthObjects, ValidateCatchesAbsurdSpecsAndParams) {
  SynthRng rng(1);
  const ObjectSpec good = RandomObjectSpec(ObjectCategory::kMug, rng);
  EXPECT_TRUE(good.Validate().empty());
  const auto bad = [&](auto change) {
    ObjectSpec s = good;
    change(s);
    return !s.Validate().empty();
  };
  EXPECT_TRUE(bad([](ObjectSpec& s) { s.id = 0; }));
  EXPECT_TRUE(bad([](ObjectSpec& s) { s.id = 256; }));
  EXPECT_TRUE(bad([](ObjectSpec& s) { s.size_m[1] = -0.1; }));
  EXPECT_TRUE(bad([](ObjectSpec& s) { s.size_m[0] = std::nan(""); }));
  EXPECT_TRUE(bad([](ObjectSpec& s) { s.size_m = {5, 5, 5}; }));
  EXPECT_TRUE(bad([](ObjectSpec& s) { s.center_m[2] = INFINITY; }));
  EXPECT_TRUE(bad([](ObjectSpec& s) { s.rotation = cv::Matx33d::eye() * 2; }));
  EXPECT_TRUE(bad([](ObjectSpec& s) { s.rotation = cv::Matx33d(-1, 0, 0, 0, 1, 0, 0, 0, 1); }));
  EXPECT_TRUE(bad([](ObjectSpec& s) { s.albedo_bgr[1] = 1.5f; }));
  EXPECT_TRUE(bad([](ObjectSpec& s) { s.size_m[0] = s.size_m[2]; })) << "a mug needs its handle";
  EXPECT_TRUE(bad([](ObjectSpec& s) { s.category = static_cast<ObjectCategory>(9); }));
  ObjectSpec wrong = good;
  wrong.id = 0;
  Scene scene;
  EXPECT_THROW(AddObject(scene, wrong), InvalidArgument);
  EXPECT_THROW(AddObject(scene, good, 300), InvalidArgument);
  EXPECT_TRUE(scene.primitives.empty());
  EXPECT_TRUE(scene.objects.empty());
  Primitive p = Primitive::Sphere({0, 0, 1}, 0.1).WithObject(256);
  EXPECT_FALSE(p.Validate().empty());
  EXPECT_EQ(Primitive::Sphere({0, 0, 1}, 0.1).WithObject(4).Transformed(Extrinsics{}).object_id, 4);

  SynthParams params;
  params.object_categories = {static_cast<ObjectCategory>(17)};
  EXPECT_FALSE(params.Validate().empty());
  params.object_categories.clear();
  params.objects = static_cast<ObjectMode>(5);
  EXPECT_FALSE(params.Validate().empty());
  EXPECT_THROW(SynthSequence(params, SmallCalibration(), 1), InvalidArgument);
}

// ---- CLI
// --------------------------------------------------------------------------------------------

TEST(SynthObjects, CliWritesObjectMasksOnlyWhenThereAreObjects) {
  test::TempDir dir("rgbdhand-synth-objects");
  const std::string common = " --frames 2 --seed 5 --color-size 160x90 --noise none -q";
  ASSERT_EQ(test::RunCli("synth --out " + test::ShellQuote(dir / "held") +
                         " --objects held --object-categories cup,mug" + common)
                .code,
            0);
  const RecordingReader reader = RecordingReader::Open(dir / "held");
  ASSERT_EQ(reader.size(), 2);
  for (int i = 0; i < reader.size(); ++i) {
    const FrameGroundTruth gt = GroundTruthFromJson(reader.GroundTruth(i).value());
    ASSERT_EQ(gt.objects.size(), 1u);
    EXPECT_TRUE(gt.objects[0].category == ObjectCategory::kCup ||
                gt.objects[0].category == ObjectCategory::kMug);
    const cv::Mat mask = cv::imread((dir / "held" / gt.object_mask).string(), cv::IMREAD_UNCHANGED);
    const cv::Mat mask_color =
        cv::imread((dir / "held" / gt.object_mask_color).string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(mask.type(), CV_8UC1);
    EXPECT_EQ(mask.size(), cv::Size(512, 424));
    EXPECT_EQ(mask_color.size(), cv::Size(160, 90));
    EXPECT_EQ(cv::countNonZero(mask == gt.objects[0].id), gt.objects[0].mask_area_px);
  }
  ASSERT_EQ(test::RunCli("synth --out " + test::ShellQuote(dir / "none") + common).code, 0);
  EXPECT_FALSE(fs::exists(dir / "none" / "object_masks"));
  EXPECT_EQ(RecordingReader::Open(dir / "none").GroundTruth(0).value().find("object"),
            std::string::npos);
  const test::CliResult unknown =
      test::RunCli("synth --out " + test::ShellQuote(dir / "x") +
                   " --objects held --object-categories cup,plate" + common);
  EXPECT_EQ(unknown.code, 2);
  EXPECT_NE(unknown.out.find("plate"), std::string::npos) << unknown.out;
  EXPECT_EQ(
      test::RunCli("synth --out " + test::ShellQuote(dir / "x") + " --objects flying" + common)
          .code,
      2);
  EXPECT_FALSE(fs::exists(dir / "x"));
  const test::CliResult help = test::RunCli("synth --help");
  EXPECT_NE(help.out.find("--object-categories"), std::string::npos);
  EXPECT_NE(help.out.find("held"), std::string::npos);
}

}  // namespace
}  // namespace rgbdhand
