// Objects held in the hand (issue 9): segmentation next to a hand, centre and distance, features,
// the linear SVM, model files and the train/eval objects commands.

#include <cmath>
#include <fstream>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "rgbdhand/camera.h"
#include "rgbdhand/error.h"
#include "rgbdhand/image_io.h"
#include "rgbdhand/object_model_io.h"
#include "rgbdhand/objects.h"
#include "rgbdhand/synth_render.h"
#include "support/cli_runner.h"
#include "support/error_of.h"
#include "support/synthetic.h"
#include "support/temp_dir.h"

namespace rgbdhand {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

// ---- a scene built from primitives: a fist-sized box (hand 1), a forearm below it (labelled hand
// 2 so it stays out of the hand mask), a wall behind, optionally an object and a table -----------

struct TestScene {
  CameraIntrinsics k = PresetCalibration(CameraPreset::kKinectV2).depth;
  cv::Mat depth;          // CV_16UC1 mm
  cv::Mat object_mask;    // 255 = the object's pixels
  cv::Mat forearm_mask;   // 255 = forearm pixels
  cv::Mat wall_mask;
  cv::Mat table_mask;
  cv::Mat body_mask;
  HandObservation hand;
  cv::Point3d object_center_m{0, 0, 0};
  Scene scene;  // what was rendered (primitive 0 the wall, 1 the fist)
};

struct SceneOptions {
  bool object = true;
  bool cylinder = false;      // a cylinder (r 4 cm) instead of the box
  bool disc = false;          // ... a wide flat one (r 8 cm, 5 cm high), bowl-like
  bool forearm = true;
  bool table = false;         // the hand rests on a table top instead of holding anything
  double roll_deg = 0;        // the object rolled in the image plane about its centre
  double depth_m = 1.5;       // the fist's front
  double object_dx_m = 0.08;  // the object's centre beside the fist's centre
  double body_gap_m = 0;      // > 0: a body (a wide box) this far behind the object's centre
};

TestScene MakeScene(const SceneOptions& o) {
  TestScene t;
  Scene s;
  const double z = o.depth_m;
  const double hy = o.table ? 0.30 : 0.0;  // on a table the hand is lower in the image
  s.primitives.push_back(Primitive::Plane({0, 0, z + 1.5}, {0, 0, -1}));  // 0: wall
  s.primitives.push_back(Primitive::Box({0, hy, z + 0.03}, cv::Matx33d::eye(), {0.045, 0.05, 0.03}).WithLabels(1, 1));
  int object = -1, forearm = -1, table = -1, body = -1;
  if (o.forearm) {
    forearm = static_cast<int>(s.primitives.size());
    s.primitives.push_back(Primitive::Capsule({0, hy + 0.06, z + 0.04}, {0, hy + 0.32, z + 0.12}, 0.03).WithLabels(2, 1));
  }
  if (o.object) {
    object = static_cast<int>(s.primitives.size());
    const cv::Matx33d rot = AxisAngle({0, 0, 1}, o.roll_deg * CV_PI / 180);
    if (o.cylinder) {
      // front 2 cm behind the fist's front, touching its side
      const double r = o.disc ? 0.08 : 0.04, hh = o.disc ? 0.025 : 0.08;
      t.object_center_m = {0.045 + r, hy, z + 0.02 + r};
      s.primitives.push_back(Primitive::Cylinder(cv::Vec3d(t.object_center_m.x, t.object_center_m.y, t.object_center_m.z),
                                                 rot, r, hh));
    } else {
      t.object_center_m = {o.object_dx_m, hy, z + 0.02 + 0.03};
      s.primitives.push_back(Primitive::Box(cv::Vec3d(t.object_center_m.x, t.object_center_m.y, t.object_center_m.z),
                                            rot, {0.035, 0.075, 0.03}));
    }
  }
  if (o.body_gap_m > 0) {
    body = static_cast<int>(s.primitives.size());
    const double front = t.object_center_m.z + o.body_gap_m;
    s.primitives.push_back(Primitive::Box({0.05, hy + 0.1, front + 0.05}, cv::Matx33d::eye(), {0.35, 0.4, 0.05}));
  }
  if (o.table) {
    table = static_cast<int>(s.primitives.size());
    s.primitives.push_back(Primitive::Box({0, hy + 0.05 + 0.01, z + 0.3}, cv::Matx33d::eye(), {0.6, 0.01, 0.5}));
  }
  const RenderedView v = RasterizeScene(s, t.k);
  t.depth = MakeDepthImage(s, v, t.k, 0.001, NoDepthNoise(), 1);
  t.object_mask = v.primitive == object;
  t.forearm_mask = v.primitive == forearm;
  t.wall_mask = v.primitive == 0;
  t.table_mask = v.primitive == table;
  t.body_mask = v.primitive == body;
  const cv::Mat hand_mask = v.primitive == 1;
  HandObservation& h = t.hand;
  h.id = 1;
  h.bbox_px = cv::boundingRect(hand_mask);
  h.mask = hand_mask(h.bbox_px).clone();
  h.area_px = cv::countNonZero(h.mask);
  const cv::Moments m = cv::moments(h.mask, true);
  h.palm_center_px = {h.bbox_px.x + m.m10 / m.m00, h.bbox_px.y + m.m01 / m.m00};
  h.metric = true;
  h.palm_center_m = BackProject(t.k, h.palm_center_px.x, h.palm_center_px.y, z);
  h.mean_depth_m = z;
  h.axis_dir = {0, -1};
  const cv::Point2d a = Project(t.k, {0.045, hy + 0.05, z}), b = Project(t.k, {-0.045, hy + 0.05, z});
  h.wrist_a_px = a;
  h.wrist_b_px = b;
  h.wrist_found = o.forearm;
  t.scene = s;
  return t;
}

ObjectContext Ctx(const TestScene& t) {
  return ObjectContext{.depth = t.depth, .depth_unit_m = 0.001, .intrinsics = t.k, .skin_at_depth = {},
                       .color_at_depth = {}};
}

cv::Mat FullMask(const DetectedObject& d, cv::Size size) {
  cv::Mat full = cv::Mat::zeros(size, CV_8UC1);
  d.mask.copyTo(full(d.bbox_px));
  return full;
}

double IoU(const cv::Mat& a, const cv::Mat& b) {
  const double i = cv::countNonZero(a & b), u = cv::countNonZero(a | b);
  return u > 0 ? i / u : 0;
}

TEST(Objects, SegmentsBoxHeldBesideHand) {
  const TestScene t = MakeScene({});
  const cv::Mat depth_before = t.depth.clone();
  const std::optional<DetectedObject> d = SegmentHeldObject(Ctx(t), t.hand);
  ASSERT_TRUE(d.has_value());
  EXPECT_EQ(d->hand_id, 1);
  const cv::Mat full = FullMask(*d, t.depth.size());
  EXPECT_GE(IoU(full, t.object_mask), 0.8);
  cv::Mat hand_full = cv::Mat::zeros(t.depth.size(), CV_8UC1);
  t.hand.mask.copyTo(hand_full(t.hand.bbox_px));
  EXPECT_EQ(cv::countNonZero(full & hand_full), 0) << "the hand's pixels are not the object's";
  EXPECT_EQ(cv::countNonZero(full & t.wall_mask), 0) << "the wall behind is not the object";
  ASSERT_GT(cv::countNonZero(t.forearm_mask), 100);
  EXPECT_LT(cv::countNonZero(full & t.forearm_mask), 5) << "the forearm beyond the wrist is excluded";
  EXPECT_EQ(d->area_px, cv::countNonZero(d->mask));
  EXPECT_NEAR(d->extent_m[0], 0.07, 0.012);
  EXPECT_NEAR(d->extent_m[1], 0.15, 0.02);
  EXPECT_EQ(cv::countNonZero(t.depth != depth_before), 0) << "the input is not modified";
}

TEST(Objects, SkinMaskGivesBackObjectPixelsInsideTheHandMask) {
  TestScene t = MakeScene({});
  // The hand segmentation swallowed part of the object: widen the hand mask over it; the skin mask
  // says which pixels are really skin.
  cv::Mat hand_full = cv::Mat::zeros(t.depth.size(), CV_8UC1);
  t.hand.mask.copyTo(hand_full(t.hand.bbox_px));
  const cv::Mat skin = hand_full.clone();
  const cv::Rect grown(t.hand.bbox_px.x, t.hand.bbox_px.y, t.hand.bbox_px.width + 12, t.hand.bbox_px.height);
  hand_full(grown).setTo(255, (t.depth(grown) > 0) & (t.depth(grown) < 1600));
  t.hand.bbox_px = grown;
  t.hand.mask = hand_full(grown).clone();
  const ObjectContext without = Ctx(t);
  ObjectContext with = Ctx(t);
  with.skin_at_depth = skin;
  const auto a = SegmentHeldObject(without, t.hand, {});
  const auto b = SegmentHeldObject(with, t.hand, {.skin_dilate_px = 0});
  ASSERT_TRUE(b.has_value());
  EXPECT_GE(IoU(FullMask(*b, t.depth.size()), t.object_mask), 0.8);
  if (a) {
    EXPECT_LT(a->area_px, b->area_px);
  }
  EXPECT_EQ(cv::countNonZero(FullMask(*b, t.depth.size()) & skin), 0) << "skin pixels are never the object's";
}

TEST(Objects, BareHandGivesNoObject) {
  const TestScene t = MakeScene({.object = false});
  EXPECT_FALSE(SegmentHeldObject(Ctx(t), t.hand).has_value());
}

TEST(Objects, SupportingPlaneIsNotAnObject) {
  const TestScene t = MakeScene({.object = false, .forearm = false, .table = true});
  ASSERT_GT(cv::countNonZero(t.table_mask), 2000);
  const auto d = SegmentHeldObject(Ctx(t), t.hand, {.forearm_half_width_m = 0});  // planes only
  EXPECT_FALSE(SegmentHeldObject(Ctx(t), t.hand).has_value()) << "the defaults";
  if (d) {
    EXPECT_LT(cv::countNonZero(FullMask(*d, t.depth.size()) & t.table_mask), 0.2 * d->area_px);
  }
  // Without the plane removal the table top is taken (so the test sees the removal work).
  const auto raw =
      SegmentHeldObject(Ctx(t), t.hand, {.forearm_half_width_m = 0, .max_area_m2 = 10, .remove_planes = false});
  ASSERT_TRUE(raw.has_value());
  EXPECT_GT(cv::countNonZero(FullMask(*raw, t.depth.size()) & t.table_mask), 0.8 * raw->area_px);
  EXPECT_FALSE(d.has_value());
}

TEST(Objects, ObjectPressedAgainstTheBodyIsKeptByTheStricterStep) {
  // A cup 2.5 cm in front of the shirt: the depth steps from its silhouette edge to the body are within
  // the default growing step, so at that step cup and body are one component reaching far from the
  // palm, and much of the cup goes with it as "the arm"; the stricter step (2 cm) separates them.
  const TestScene t = MakeScene({.cylinder = true, .forearm = false, .depth_m = 1.2, .body_gap_m = 0.025});
  ASSERT_GT(cv::countNonZero(t.body_mask), 10000);
  const ObjectSegmentParams defaults;
  ASSERT_GT(defaults.strict_grow_step_m, 0) << "on by default";
  ObjectSegmentParams off = defaults;
  off.strict_grow_step_m = 0;
  const auto with = SegmentHeldObject(Ctx(t), t.hand, defaults);
  const auto without = SegmentHeldObject(Ctx(t), t.hand, off);
  ASSERT_TRUE(with.has_value());
  const cv::Mat full = FullMask(*with, t.depth.size());
  EXPECT_GE(IoU(full, t.object_mask), 0.8);
  EXPECT_LT(cv::countNonZero(full & t.body_mask), 0.05 * with->area_px) << "the body stays out";
  const double iou_without = without ? IoU(FullMask(*without, t.depth.size()), t.object_mask) : 0.0;
  EXPECT_LT(iou_without, IoU(full, t.object_mask) - 0.25)
      << "at the default step alone much of the cup goes with the body (IoU " << iou_without << ")";
  // Without a body behind, the stricter pass changes nothing (no arm removed, or the larger result kept).
  const TestScene free = MakeScene({.cylinder = true, .depth_m = 1.2});
  const auto a = SegmentHeldObject(Ctx(free), free.hand, defaults), b = SegmentHeldObject(Ctx(free), free.hand, off);
  ASSERT_TRUE(a && b);
  EXPECT_EQ(cv::countNonZero(FullMask(*a, free.depth.size()) != FullMask(*b, free.depth.size())), 0);
  off.strict_grow_step_m = 0.05;  // not stricter than grow_step_m
  EXPECT_FALSE(off.Validate().empty());
}

TEST(Objects, CylinderCentreAndDistanceWithinOneCentimetre) {
  for (const double z : {1.2, 2.0, 2.8}) {
    const TestScene t = MakeScene({.cylinder = true, .depth_m = z});
    const auto d = SegmentHeldObject(Ctx(t), t.hand);
    ASSERT_TRUE(d.has_value()) << z;
    const cv::Point3d c = t.object_center_m;
    EXPECT_LT(cv::norm(d->center_m - c), 0.01) << "category-free centre at " << z;
    EXPECT_NEAR(d->distance_m, cv::norm(c), 0.01) << z;
    EXPECT_LT(d->surface_center_m.z, c.z - 0.02) << "the visible surface is in front of the centre";
    // The category's depth model (a cup is round): the same within 6 mm.
    const double push = ObjectCenterPushM("cup", d->extent_m[0], 0.8);
    const cv::Point3d s = d->surface_center_m;
    const cv::Point3d cup = s + s * (push / cv::norm(s));
    EXPECT_LT(cv::norm(cup - c), 0.006) << z;
    EXPECT_NEAR(d->extent_m[0], 0.08, 0.012) << z;
    const cv::Point2d pc = Project(t.k, d->center_m);
    EXPECT_NEAR(d->center_px.x, pc.x, 1e-6);
  }
}

TEST(Objects, FeaturesHaveFixedLengthAndAreRotationNormalised) {
  const ObjectFeatureParams p;
  const int n = p.Length();
  ASSERT_GT(n, 100);
  auto features = [&](double roll, const ObjectFeatureParams& fp, bool disc = false) {
    const TestScene t = MakeScene({.cylinder = disc, .disc = disc, .forearm = false, .roll_deg = roll, .depth_m = 1.2});
    const auto d = ObjectFromMask(Ctx(t), t.object_mask, 1);
    EXPECT_TRUE(d.has_value());
    const std::vector<float> f = ObjectFeatures(Ctx(t), *d, fp);
    EXPECT_EQ(static_cast<int>(f.size()), fp.Length());
    return f;
  };
  const size_t scalars = static_cast<size_t>(p.ScalarCount());
  ASSERT_EQ(scalars, 15u);  // 6 metric + 7 shape + 2 colour match
  auto dist = [&](const std::vector<float>& a, const std::vector<float>& b) {
    double s = 0;
    for (size_t i = 0; i + scalars < a.size(); ++i) s += (a[i] - b[i]) * (a[i] - b[i]);  // HOG part
    return std::sqrt(s);
  };
  ObjectFeatureParams fixed = p;
  fixed.rotate = false;
  const auto up = features(0, p), rolled = features(28, p);
  const auto up_fixed = features(0, fixed), rolled_fixed = features(28, fixed);
  EXPECT_LT(dist(up, rolled), 0.75 * dist(up_fixed, rolled_fixed)) << "rotating the crop makes them closer";
  const auto other = features(0, p, true);
  EXPECT_LT(dist(up, rolled), dist(up, other)) << "a rolled box is nearer to the box than a flat disc is";
  // The metric part does not depend on the roll either.
  EXPECT_NEAR(up[static_cast<size_t>(n) - scalars], rolled[static_cast<size_t>(n) - scalars], 0.012);
}

// The shape values (the last 7): solidity, holes, deepest concavity, plane RMS (m), plane RMS over
// the size, bulge along the region's major and minor axes (m; negative = towards the camera).
std::vector<float> ShapePart(const TestScene& t, const cv::Mat& mask) {
  const auto d = ObjectFromMask(Ctx(t), mask, 1);
  EXPECT_TRUE(d.has_value());
  if (!d) return {};
  const ObjectFeatureParams fp;
  const std::vector<float> f = ObjectFeatures(Ctx(t), *d, fp);
  const auto shape = f.end() - fp.ScalarCount() + 6;  // after the 6 metric values
  return {shape, shape + 7};
}

// The colour cameras of the colour-context tests (no image yet): the depth camera itself, or the
// depth camera at twice the resolution, 5 cm to its side (a Kinect-like baseline).
ColorView SameAsDepth(const CameraIntrinsics& k) { return {cv::Mat(), k, Extrinsics{}}; }

ColorView FinerAndBeside(const CameraIntrinsics& k) {
  ColorView c{cv::Mat(), k, Extrinsics{}};
  c.intrinsics.fx *= 2, c.intrinsics.fy *= 2, c.intrinsics.cx = 2 * k.cx + 0.5, c.intrinsics.cy = 2 * k.cy + 0.5;
  c.intrinsics.width *= 2, c.intrinsics.height *= 2;
  c.depth_to_color.translation_m = {0.05, 0, 0};
  return c;
}

// The colours of a colour-context scene (BGR albedos).
struct SceneColors {
  cv::Vec3f wall{0.8f, 0.8f, 0.8f}, object{0.2f, 0.2f, 0.25f}, handle{0.1f, 0.1f, 0.1f};
};

// The scene seen by `cam`: a light wall, a skin-coloured fist, a dark object; `handle` adds a dark
// bar right of the object to the colour view only (a part the depth sensor does not see).
ColorView Seen(const TestScene& t, ColorView cam, bool handle, const SceneColors& colors = {}) {
  Scene s = t.scene;
  s.primitives[0].albedo_bgr = colors.wall;
  s.primitives[1].albedo_bgr = {0.45f, 0.55f, 0.8f};
  for (size_t i = 2; i < s.primitives.size(); ++i) s.primitives[i].albedo_bgr = colors.object;
  if (handle) {
    const cv::Vec3d c(t.object_center_m.x + 0.035 + 0.015, t.object_center_m.y, t.object_center_m.z);
    s.primitives.push_back(Primitive::Box(c, cv::Matx33d::eye(), {0.015, 0.035, 0.006}).WithAlbedo(colors.handle));
  }
  const Scene seen = TransformScene(s, cam.depth_to_color);
  cam.image = ShadeColor(seen, RasterizeScene(seen, cam.intrinsics), cam.intrinsics);
  return cam;
}

TEST(Objects, ColorChannelSeesPartsWithoutDepthAndIsRegisteredThroughTheCalibration) {
  const TestScene t = MakeScene({.forearm = false, .depth_m = 1.2});
  ObjectFeatureParams fp;
  ASSERT_TRUE(fp.color_channel) << "on by default";
  fp.color_match_channel = false;  // its own test below
  const size_t hog = static_cast<size_t>((fp.Length() - fp.ScalarCount()) / 4);  // mask, depth, normal, colour
  const size_t color_begin = 3 * hog, color_end = 4 * hog;
  auto features = [&](const ColorView& color) {
    ObjectContext ctx = Ctx(t);
    ctx.color = color;
    auto d = ObjectFromMask(ctx, t.object_mask, 1);
    EXPECT_TRUE(d.has_value());
    d->hand_px = t.hand.palm_center_px;
    return ObjectFeatures(ctx, *d, fp);
  };
  auto dist = [&](const std::vector<float>& a, const std::vector<float>& b) {
    double s = 0;
    for (size_t i = color_begin; i < color_end; ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
    return std::sqrt(s);
  };
  const ColorView same = SameAsDepth(t.k), finer = FinerAndBeside(t.k);
  const std::vector<float> none = features(same);
  const std::vector<float> a = features(Seen(t, same, false));
  const std::vector<float> b = features(Seen(t, finer, false));
  const std::vector<float> handle = features(Seen(t, finer, true));
  ASSERT_EQ(a.size(), static_cast<size_t>(fp.Length()));
  for (size_t i = color_begin; i < color_end; ++i) ASSERT_EQ(none[i], 0.f) << "no colour: a blank channel";
  for (size_t i = 0; i < a.size(); ++i) {
    if (i >= color_begin && i < color_end) continue;
    ASSERT_EQ(a[i], none[i]) << "the depth channels do not see the colour (value " << i << ")";
    ASSERT_EQ(handle[i], none[i]) << "nor the colour-only handle (value " << i << ")";
  }
  const double registered = dist(a, b), with_handle = dist(b, handle);
  EXPECT_GT(dist(a, none), 1.0) << "the object's outline shows in colour";
  EXPECT_GT(with_handle, 0.5) << "the handle, which has no depth, shows in the colour channel";
  EXPECT_LT(registered, 0.5 * with_handle)
      << "a colour camera of twice the resolution 5 cm beside the depth camera gives nearly the same window ("
      << registered << " vs the handle's " << with_handle << ")";

  // A finer colour window of its own: 56 px of 8 px cells, 6 x 6 blocks of 4 x 9 values; the
  // depth channels keep theirs. A window that is not a multiple of the cell is refused.
  ObjectFeatureParams finer_window = fp;
  finer_window.color_window_px = 56;
  EXPECT_EQ(finer_window.Length(), static_cast<int>(3 * hog) + 6 * 6 * 36 + fp.ScalarCount());
  finer_window.color_window_px = 50;
  EXPECT_FALSE(finer_window.Validate().empty());

  // A crop wholly outside the colour image: blank too, no error.
  ColorView away = Seen(t, same, false);
  away.depth_to_color.translation_m = {5.0, 0, 0};
  const std::vector<float> outside = features(away);
  for (size_t i = color_begin; i < color_end; ++i) ASSERT_EQ(outside[i], 0.f);
}

TEST(Objects, ColorMatchSeesAHandleOfTheObjectsColourAgainstABackgroundOfTheSameGrey) {
  // A red object and its handle (colour only, right of the object: away from the hand) before a
  // greenish wall of the same grey level: the grey channel barely sees the handle, the likeness to
  // the object's colour does, and the object-coloured share grows on the side away from the hand.
  const TestScene t = MakeScene({.forearm = false, .depth_m = 1.2});
  const ObjectFeatureParams fp;
  ASSERT_TRUE(fp.color_match_channel) << "on by default";
  const size_t hog = static_cast<size_t>((fp.Length() - fp.ScalarCount()) / 5);  // + colour, colour match
  ASSERT_EQ(fp.Length(), static_cast<int>(5 * hog) + fp.ScalarCount());
  const SceneColors same_grey{.wall = {0.3f, 0.5f, 0.28f}, .object = {0.2f, 0.25f, 0.8f}, .handle = {0.2f, 0.25f, 0.8f}};
  const auto grey = [](const cv::Vec3f& c) { return 0.114 * c[0] + 0.587 * c[1] + 0.299 * c[2]; };
  ASSERT_NEAR(grey(same_grey.wall), grey(same_grey.object), 0.01);
  auto features = [&](bool handle) {
    ObjectContext ctx = Ctx(t);
    ctx.color = Seen(t, FinerAndBeside(t.k), handle, same_grey);
    // Sensor noise (the same in both views): HOG's block normalisation would otherwise turn an edge
    // of a grey level or two into a full-strength gradient.
    cv::Mat noise(ctx.color.image.size(), CV_16SC3);
    cv::RNG rng(7);
    rng.fill(noise, cv::RNG::NORMAL, 0, 4);
    cv::Mat noisy;
    ctx.color.image.convertTo(noisy, CV_16SC3);
    noisy += noise;
    noisy.convertTo(ctx.color.image, CV_8UC3);
    auto d = ObjectFromMask(ctx, t.object_mask, 1);
    EXPECT_TRUE(d.has_value());
    d->hand_px = t.hand.palm_center_px;
    return ObjectFeatures(ctx, *d, fp);
  };
  auto dist = [](const std::vector<float>& a, const std::vector<float>& b, size_t begin, size_t end) {
    double s = 0;
    for (size_t i = begin; i < end; ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
    return std::sqrt(s);
  };
  const std::vector<float> plain = features(false), handle = features(true);
  const double in_grey = dist(plain, handle, 3 * hog, 4 * hog), in_match = dist(plain, handle, 4 * hog, 5 * hog);
  EXPECT_GT(in_match, 0.5) << "the handle shows in the likeness to the object's colour";
  EXPECT_GT(in_match, 2 * in_grey) << "more than in grey (" << in_match << " vs " << in_grey << ")";
  const size_t away = plain.size() - 2, near = plain.size() - 1;  // the last two values
  EXPECT_LT(plain[away], 0.05) << "the wall is not the object's colour";
  EXPECT_GT(handle[away], plain[away] + 0.08) << "the handle's share beside the region, away from the hand";
  EXPECT_LT(std::abs(handle[near] - plain[near]), 0.03) << "nothing changed on the hand's side";

  // A region too thin to erode in the colour window (a 1 px line) takes its colour from the mask
  // itself, and leaves nothing behind for the next call: the same object gives the same features
  // after it.
  {
    ObjectContext ctx = Ctx(t);
    ctx.color = Seen(t, FinerAndBeside(t.k), true, same_grey);
    cv::Mat line = cv::Mat::zeros(t.depth.size(), CV_8UC1);
    const cv::Rect object_box = cv::boundingRect(t.object_mask);
    line(cv::Rect(object_box.x, object_box.y + object_box.height / 2, object_box.width, 1)).setTo(255);
    line &= t.object_mask;
    auto whole = ObjectFromMask(ctx, t.object_mask, 1);
    auto thin = ObjectFromMask(ctx, line, 1);
    ASSERT_TRUE(whole && thin);
    whole->hand_px = thin->hand_px = t.hand.palm_center_px;
    const std::vector<float> before = ObjectFeatures(ctx, *whole, fp);
    const std::vector<float> of_line = ObjectFeatures(ctx, *thin, fp);
    EXPECT_TRUE(std::all_of(of_line.begin(), of_line.end(), [](float v) { return std::isfinite(v); }));
    EXPECT_EQ(ObjectFeatures(ctx, *whole, fp), before);
  }

  // Without colour: blank; without the colour channel the match channel is refused.
  const std::vector<float> none = ObjectFeatures(Ctx(t), *ObjectFromMask(Ctx(t), t.object_mask, 1), fp);
  for (size_t i = 4 * hog; i < 5 * hog; ++i) ASSERT_EQ(none[i], 0.f);
  EXPECT_EQ(none[away], 0.f);
  ObjectFeatureParams no_color = fp;
  no_color.color_channel = false;
  EXPECT_FALSE(no_color.Validate().empty());
  no_color.color_match_channel = false;
  EXPECT_TRUE(no_color.Validate().empty());
  EXPECT_EQ(no_color.Length(), static_cast<int>(3 * hog) + no_color.ScalarCount());
  EXPECT_EQ(no_color.ScalarCount(), 13);
}

TEST(Objects, ShapeFeaturesSeeHolesConcavitiesAndCurvature) {
  const TestScene box = MakeScene({.forearm = false, .depth_m = 1.2});
  const std::vector<float> plain = ShapePart(box, box.object_mask);
  ASSERT_EQ(plain.size(), 7u);

  EXPECT_GT(plain[0], 0.9) << "a box's face is convex";
  EXPECT_EQ(plain[1], 0.f) << "and has no hole";
  EXPECT_LT(plain[2], 0.08);
  // A flat face (its side face shows as a column of pixels 3 cm behind it, off the optical axis).
  EXPECT_LT(plain[3], 0.005);
  EXPECT_LT(std::abs(plain[5]), 0.006);
  EXPECT_LT(std::abs(plain[6]), 0.006);

  const cv::Rect b = cv::boundingRect(box.object_mask);
  cv::Mat ring = box.object_mask.clone();  // a handle's ring: a hole inside the outline
  ring(cv::Rect(b.x + b.width / 3, b.y + b.height / 3, b.width / 3, b.height / 4)).setTo(0);
  const std::vector<float> holed = ShapePart(box, ring);
  EXPECT_GT(holed[1], 0.04);
  EXPECT_LT(holed[1], 0.15);
  cv::Mat notch = box.object_mask.clone();  // a C: cut from the left side to the middle
  notch(cv::Rect(b.x, b.y + b.height / 3, b.width / 2, b.height / 3)).setTo(0);
  const std::vector<float> c = ShapePart(box, notch);
  EXPECT_LT(c[0], 0.85) << "solidity drops";
  EXPECT_GT(c[2], 0.2) << "the notch is deep against the hull's size";
  EXPECT_EQ(c[1], 0.f);

  // An upright cylinder (r 4 cm, 16 cm high): curved across (the minor axis), straight along.
  const TestScene cyl = MakeScene({.cylinder = true, .forearm = false, .depth_m = 1.2});
  const std::vector<float> round = ShapePart(cyl, cyl.object_mask);

  EXPECT_GT(round[3], 2 * plain[3]) << "a curved surface is off its plane";
  EXPECT_GT(round[4], 2 * plain[4]);
  EXPECT_LT(round[6], -0.02) << "bulges towards the camera across its axis (r = 4 cm)";
  EXPECT_LT(std::abs(round[5]), 0.003) << "and not along it";
}

TEST(Objects, MirroredSceneGivesTheSameCropWhenTheHandSideIsNormalised) {
  // The box right of the fist, and the same depth image mirrored (box left of the fist): with
  // `mirror` the crops agree (the hand on the left in both); without, they are mirror images.
  const TestScene t = MakeScene({.forearm = false, .depth_m = 1.2});
  TestScene m = t;
  cv::flip(t.depth, m.depth, 1);
  cv::Mat object_mask;
  cv::flip(t.object_mask, object_mask, 1);
  const double w = t.depth.cols - 1;
  auto crop = [&](const TestScene& s, const cv::Mat& mask, cv::Point2d hand_px, bool mirror) {
    auto d = ObjectFromMask(Ctx(s), mask, 1);
    EXPECT_TRUE(d.has_value());
    EXPECT_FALSE(std::isfinite(d->hand_px.x)) << "a given mask has no hand";
    d->hand_px = hand_px;
    ObjectFeatureParams fp;
    fp.mirror = mirror;
    fp.normal_channel = false;  // the intrinsics' centre is not mid-image: normals differ a little
    std::vector<float> f = ObjectFeatures(Ctx(s), *d, fp);
    f.resize(f.size() - static_cast<size_t>(fp.ScalarCount()));
    return f;
  };
  const cv::Point2d hand = t.hand.palm_center_px, hand_m(w - hand.x, hand.y);
  auto dist = [](const std::vector<float>& a, const std::vector<float>& b) {
    double s = 0;
    for (size_t i = 0; i < a.size(); ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
    return std::sqrt(s);
  };
  const double with = dist(crop(t, t.object_mask, hand, true), crop(m, object_mask, hand_m, true));
  const double without = dist(crop(t, t.object_mask, hand, false), crop(m, object_mask, hand_m, false));
  EXPECT_LT(with, 0.25 * without) << with << " vs " << without;
  EXPECT_GT(without, 0.5);
}

TEST(Objects, PartsCutOffByEdgeHolesAreAttached) {
  // A handle 4 cm behind the box's back edge, two wall pixels from it (as a ToF sensor's edge holes
  // leave it): depth continuity cannot reach it, attach_gap_px (off by default) does; a larger
  // block there (an arm) is not attached.
  const TestScene t = MakeScene({.depth_m = 1.2});
  const cv::Rect b = cv::boundingRect(t.object_mask);
  ushort back = 0;
  for (int r = b.y; r < b.br().y; ++r)
    for (int c = b.x; c < b.br().x; ++c)
      if (t.object_mask.at<uint8_t>(r, c)) back = std::max(back, t.depth.at<ushort>(r, c));
  auto with_block = [&](int rows, int cols) {
    TestScene s = t;
    s.depth = t.depth.clone();
    const cv::Rect block(b.br().x + 2, b.y + b.height / 3, cols, rows);
    s.depth(block).setTo(back + 40);
    cv::Mat m = cv::Mat::zeros(t.depth.size(), CV_8UC1);
    m(block).setTo(255);
    return std::pair{s, m};
  };
  const auto [small, small_mask] = with_block(b.height / 3, 3);
  ObjectSegmentParams off;
  off.attach_gap_px = 0;
  ObjectSegmentParams on;
  on.attach_gap_px = 3;
  const auto plain = SegmentHeldObject(Ctx(small), small.hand, off);
  const auto joined = SegmentHeldObject(Ctx(small), small.hand, on);
  ASSERT_TRUE(plain && joined);
  const int block_px = cv::countNonZero(small_mask);
  EXPECT_EQ(cv::countNonZero(FullMask(*plain, t.depth.size()) & small_mask), 0);
  EXPECT_EQ(cv::countNonZero(FullMask(*joined, t.depth.size()) & small_mask), block_px);
  EXPECT_GE(IoU(FullMask(*joined, t.depth.size()) & ~small_mask, t.object_mask), 0.8) << "the box is still there";

  const auto [big, big_mask] = with_block(b.height, b.width / 2);
  const auto not_joined = SegmentHeldObject(Ctx(big), big.hand, on);
  ASSERT_TRUE(not_joined);
  EXPECT_EQ(cv::countNonZero(FullMask(*not_joined, t.depth.size()) & big_mask), 0) << "half the box's size";
}

// Three separable clusters in feature space.
void Clusters(int dims, int per_class, uint32_t seed, std::vector<std::vector<float>>& x,
              std::vector<std::string>& y) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0.f, 0.3f);
  const std::vector<std::string> names = {"cup", "box", "book"};
  for (int c = 0; c < 3; ++c) {
    for (int i = 0; i < per_class; ++i) {
      std::vector<float> v(static_cast<size_t>(dims));
      for (int j = 0; j < dims; ++j) v[static_cast<size_t>(j)] = noise(rng) + ((j % 3) == c ? 1.0f : 0.0f);
      x.push_back(v);
      y.push_back(names[static_cast<size_t>(c)]);
    }
  }
}

ObjectModel TrainSmall() {
  const ObjectFeatureParams fp{.window_px = 16, .cell_px = 8, .bins = 4};
  std::vector<std::vector<float>> x;
  std::vector<std::string> y;
  Clusters(fp.Length(), 20, 1, x, y);
  return TrainObjectClassifier(x, y, fp, {});
}

TEST(Objects, TrainsSeparableClusters) {
  const ObjectModel m = TrainSmall();
  EXPECT_EQ(m.labels, (std::vector<std::string>{"book", "box", "cup"}));
  EXPECT_DOUBLE_EQ(m.training_accuracy, 1.0);
  const ObjectClassifier clf(m);
  std::vector<std::vector<float>> x;
  std::vector<std::string> y;
  Clusters(m.features.Length(), 10, 2, x, y);
  int correct = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    const ObjectPrediction p = clf.Predict(x[i]);
    correct += p.label == y[i];
    EXPECT_GT(p.confidence, 0.0);
    EXPECT_LE(p.confidence, 1.0);
    EXPECT_EQ(p.scores.size(), 3u);
  }
  EXPECT_EQ(correct, static_cast<int>(x.size()));
  EXPECT_THROW(clf.Predict(std::vector<float>(3, 0.f)), InvalidArgument);
}

TEST(Objects, SaveLoadRoundTripGivesIdenticalPredictions) {
  const test::TempDir dir("rgbdhand-objects");
  const ObjectModel m = TrainSmall();
  SaveObjectModel(dir / "m.yml", m);
  const ObjectModel back = LoadObjectModel(dir / "m.yml");
  EXPECT_EQ(back.labels, m.labels);
  EXPECT_EQ(back.features.Length(), m.features.Length());
  const ObjectClassifier a(m), b(back);
  std::vector<std::vector<float>> x;
  std::vector<std::string> y;
  Clusters(m.features.Length(), 5, 3, x, y);
  for (const auto& v : x) {
    const ObjectPrediction pa = a.Predict(v), pb = b.Predict(v);
    EXPECT_EQ(pa.label, pb.label);
    for (size_t i = 0; i < pa.scores.size(); ++i) EXPECT_NEAR(pa.scores[i], pb.scores[i], 1e-5);
  }
  std::ifstream in(dir / "m.yml");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_THAT(text, HasSubstr("rgbdhand-object-model"));
  EXPECT_THAT(text, ::testing::Not(HasSubstr("base64")));
}

TEST(Objects, ModelFilesWithoutTheNewerFieldsLoadWithThemOff) {
  // Models written before the shape values, the mirrored crop, the attach step and the colour channel
  // existed.
  const test::TempDir dir("rgbdhand-objects");
  ObjectFeatureParams fp{.window_px = 16, .cell_px = 8, .bins = 4};
  fp.shape = false;
  fp.mirror = false;
  fp.color_channel = false;
  fp.color_match_channel = false;
  ObjectSegmentParams sp;
  sp.attach_gap_px = 0;
  sp.strict_grow_step_m = 0;
  std::vector<std::vector<float>> x;
  std::vector<std::string> y;
  Clusters(fp.Length(), 10, 1, x, y);
  SaveObjectModel(dir / "m.yml", TrainObjectClassifier(x, y, fp, sp));
  std::ifstream in(dir / "m.yml");
  std::string line, old_text;
  int dropped = 0;
  while (std::getline(in, line)) {
    const bool newer = line.find("shape:") != std::string::npos || line.find("mirror:") != std::string::npos ||
                       line.find("attach_") != std::string::npos || line.find("color_c") != std::string::npos ||
                       line.find("color_match") != std::string::npos || line.find("strict_grow") != std::string::npos;
    dropped += newer;
    if (!newer) old_text += line + "\n";
  }
  ASSERT_EQ(dropped, 9);
  std::ofstream(dir / "old.yml") << old_text;
  const ObjectModel m = LoadObjectModel(dir / "old.yml");
  EXPECT_FALSE(m.features.shape);
  EXPECT_FALSE(m.features.mirror);
  EXPECT_FALSE(m.features.color_channel);
  EXPECT_FALSE(m.features.color_match_channel);
  EXPECT_EQ(m.segment.attach_gap_px, 0);
  EXPECT_EQ(m.segment.strict_grow_step_m, 0);
  EXPECT_EQ(m.features.Length(), fp.Length());
}

TEST(Objects, ScalarWeightDividesTheStoredScaleOfTheMetricAndShapeValues) {
  const ObjectFeatureParams fp{.window_px = 16, .cell_px = 8, .bins = 4};
  std::vector<std::vector<float>> x;
  std::vector<std::string> y;
  Clusters(fp.Length(), 10, 1, x, y);
  const ObjectModel one = TrainObjectClassifier(x, y, fp, {}, {.scalar_weight = 1});
  const ObjectModel ten = TrainObjectClassifier(x, y, fp, {}, {.scalar_weight = 10});
  const int first = fp.Length() - fp.ScalarCount();
  ASSERT_EQ(fp.ScalarCount(), 15);
  for (int j = 0; j < fp.Length(); ++j) {
    const float expected = j >= first ? one.feature_scale[static_cast<size_t>(j)] / 10 : one.feature_scale[static_cast<size_t>(j)];
    EXPECT_FLOAT_EQ(ten.feature_scale[static_cast<size_t>(j)], expected) << j;
  }
  EXPECT_THROW(TrainObjectClassifier(x, y, fp, {}, {.scalar_weight = 0.5}), InvalidArgument);
}

TEST(Objects, LoadObjectModelErrorsNameTheFile) {
  const test::TempDir dir("rgbdhand-objects");
  const fs::path missing = dir / "missing.yml";
  EXPECT_THAT(test::ErrorOf<IoError>([&] { LoadObjectModel(missing); }), HasSubstr("missing.yml"));
  const fs::path corrupt = dir / "corrupt.yml";
  std::ofstream(corrupt) << "%YAML:1.0\n---\nformat: [[[\n";
  EXPECT_THAT(test::ErrorOf<IoError>([&] { LoadObjectModel(corrupt); }), HasSubstr("corrupt.yml"));
  const fs::path wrong = dir / "gesture.yml";
  std::ofstream(wrong) << "%YAML:1.0\n---\nformat: rgbdhand-gesture-model\nversion: 1\n";
  EXPECT_THAT(test::ErrorOf<IoError>([&] { LoadObjectModel(wrong); }), HasSubstr("gesture.yml"));
  EXPECT_THAT(test::ErrorOf<IoError>([&] { LoadObjectModel(wrong); }), HasSubstr("not an object model"));
  // A valid file with one weight row dropped.
  const ObjectModel m = TrainSmall();
  SaveObjectModel(dir / "ok.yml", m);
  ObjectModel bad = m;
  const fs::path truncated = dir / "truncated.yml";
  {
    std::ifstream in(dir / "ok.yml");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const size_t at = text.find("rows: 3");
    ASSERT_NE(at, std::string::npos);
    text.replace(at, 7, "rows: 2");
    std::ofstream(truncated) << text;
  }
  EXPECT_THAT(test::ErrorOf<IoError>([&] { LoadObjectModel(truncated); }), HasSubstr("truncated.yml"));
}

TEST(Objects, InvalidArgumentsThrow) {
  const TestScene t = MakeScene({});
  EXPECT_THROW(SegmentHeldObject(Ctx(t), t.hand, {.search_radius_m = -1}), InvalidArgument);
  EXPECT_THROW(SegmentHeldObject(Ctx(t), t.hand, {.min_area_m2 = 0.5, .max_area_m2 = 0.1}), InvalidArgument);
  const cv::Mat wrong(t.depth.size(), CV_32F, cv::Scalar(1));
  const ObjectContext bad{.depth = wrong, .depth_unit_m = 0.001, .intrinsics = t.k, .skin_at_depth = {},
                          .color_at_depth = {}};
  EXPECT_THROW(SegmentHeldObject(bad, t.hand), InvalidArgument);
  const ObjectContext relative{.depth = t.depth, .depth_unit_m = 0, .intrinsics = t.k, .skin_at_depth = {},
                               .color_at_depth = {}};
  EXPECT_THROW(SegmentHeldObject(relative, t.hand), InvalidArgument);
  const auto d = SegmentHeldObject(Ctx(t), t.hand);
  ASSERT_TRUE(d.has_value());
  EXPECT_THROW(ObjectFeatures(Ctx(t), *d, {.window_px = 30}), InvalidArgument);
  EXPECT_THROW(ObjectFeatures(Ctx(t), *d, {.edge_channel = true}), InvalidArgument) << "edges need colour";
  EXPECT_THROW(ObjectFeatures(Ctx(t), DetectedObject{}, {}), InvalidArgument);
  EXPECT_THROW(TrainObjectClassifier({{1.f}}, {"a"}, {}, {}), InvalidArgument);
  EXPECT_THROW(ObjectClassifier(ObjectModel{}), InvalidArgument);
}

// ---- the commands -----------------------------------------------------------------------------

TEST(Objects, CliTrainAndEvalObjects) {
  const test::TempDir dir("rgbdhand-objects-cli");
  const std::string model = test::ShellQuote(dir / "m.yml");
  const test::CliResult train =
      test::RunCli("--quiet train objects --frames 12 --frame-step 25 --seed 2 --out " + model);
  ASSERT_EQ(train.code, 0) << train.out;
  EXPECT_THAT(train.out, HasSubstr("training accuracy"));
  ASSERT_TRUE(fs::exists(dir / "m.yml"));
  const test::CliResult eval = test::RunCli("--quiet eval objects --frames 4 --frame-step 20 --seed 6 --model " +
                                            model + " --json " + test::ShellQuote(dir / "e.json") + " --heatmap " +
                                            test::ShellQuote(dir / "h.png"));
  ASSERT_EQ(eval.code, 0) << eval.out;
  EXPECT_THAT(eval.out, HasSubstr("category accuracy"));
  EXPECT_THAT(eval.out, HasSubstr("confusion"));
  EXPECT_THAT(eval.out, HasSubstr("ms per hand"));
  std::ifstream in(dir / "e.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_TRUE(j.contains("accuracy_matched"));
  EXPECT_TRUE(j.contains("detection_rate"));
  EXPECT_TRUE(j.contains("confusion"));
  EXPECT_TRUE(fs::exists(dir / "h.png"));
  // One record per counted held object, found or not; they add up to the totals.
  ASSERT_TRUE(j["per_object"].is_array());
  ASSERT_GT(j["detected"].get<int>(), 0) << "seed 6 has held objects the model finds";
  EXPECT_EQ(j["per_object"].size(), j["held_objects"].get<size_t>());
  int found = 0, right = 0;
  for (const nlohmann::json& o : j["per_object"]) {
    EXPECT_TRUE(o.contains("frame") && o.contains("object") && o.contains("label") && o.contains("distance_m"));
    if (!o["detected"].get<bool>()) continue;
    ++found;
    right += o["predicted"] == o["label"];
    EXPECT_GT(o["iou"].get<double>(), 0.0);
    EXPECT_GE(o["distance_error_m"].get<double>(), 0.0);
  }
  EXPECT_EQ(found, j["detected"].get<int>());
  if (found > 0) {
    EXPECT_DOUBLE_EQ(double(right) / found, j["accuracy_matched"].get<double>());
  }
}

TEST(Objects, CliExitCodes) {
  const test::TempDir dir("rgbdhand-objects-cli");
  EXPECT_EQ(test::RunCli("--quiet train objects --out " + test::ShellQuote(dir / "m.yml")).code, 2)
      << "neither --frames nor --manifest";
  EXPECT_EQ(test::RunCli("--quiet eval objects --frames 2").code, 2) << "no --model";
  std::ofstream(dir / "bad.yml") << "not a model\n";
  const test::CliResult bad = test::RunCli("--quiet eval objects --frames 1 --model " + test::ShellQuote(dir / "bad.yml"));
  EXPECT_EQ(bad.code, 3) << bad.out;
  EXPECT_THAT(bad.out, HasSubstr("bad.yml"));
  std::ofstream(dir / "m.csv") << "depth,label\nd.png,cup\n";
  const test::CliResult manifest = test::RunCli("--quiet train objects --manifest " + test::ShellQuote(dir / "m.csv") +
                                                " --out " + test::ShellQuote(dir / "m.yml"));
  EXPECT_EQ(manifest.code, 3) << manifest.out;
  EXPECT_THAT(manifest.out, HasSubstr("m.csv:1"));
}

TEST(Objects, CliTrainsFromAManifestWithoutMirroring) {
  // Real samples come as masks without their hand: their crops cannot be put hand-left, so the
  // model must never mirror (the pipeline's crops, which have a hand, would differ from training).
  const test::TempDir dir("rgbdhand-objects-manifest");
  std::ofstream csv(dir / "m.csv");
  csv << "depth,mask,label\n";
  const cv::Size size(512, 424);  // Kinect v2 depth: its preset intrinsics
  for (int i = 0; i < 6; ++i) {
    const bool wide = i % 2 == 0;
    const cv::Rect box(200 + 3 * i, 180 + 2 * i, wide ? 60 : 20, wide ? 30 : 60);
    WriteImage(dir / ("d" + std::to_string(i) + ".png"), test::BoxOnPlaneDepth(size, box, 1.2, 2.5, 0.001));
    cv::Mat mask = cv::Mat::zeros(size, CV_8UC1);
    mask(box).setTo(255);
    WriteImage(dir / ("m" + std::to_string(i) + ".png"), mask);
    csv << "d" << i << ".png,m" << i << ".png," << (wide ? "box" : "bottle") << "\n";
  }
  csv.close();
  const test::CliResult r = test::RunCli("--quiet train objects --manifest " + test::ShellQuote(dir / "m.csv") +
                                         " --out " + test::ShellQuote(dir / "m.yml"));
  ASSERT_EQ(r.code, 0) << r.out;
  const ObjectModel m = LoadObjectModel(dir / "m.yml");
  EXPECT_FALSE(m.features.mirror);
  EXPECT_TRUE(m.features.shape);
  EXPECT_EQ(m.training_samples, 6);
  EXPECT_EQ(m.labels, (std::vector<std::string>{"bottle", "box"}));
}

}  // namespace
}  // namespace rgbdhand
