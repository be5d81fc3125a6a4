#include "rgbdhand/synth_objects.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "rgbdhand/error.h"
#include "rgbdhand/synth_render.h"

namespace rgbdhand {

namespace {

bool Finite(const cv::Vec3d& v) {
  return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

/// HSV hue (0..1) and saturation (0..1) of a BGR colour.
void HueSaturation(const cv::Vec3f& bgr, double* hue, double* saturation) {
  const double b = bgr[0], g = bgr[1], r = bgr[2];
  const double mx = std::max({r, g, b});
  const double mn = std::min({r, g, b});
  const double d = mx - mn;
  *saturation = mx > 0 ? d / mx : 0;
  if (d <= 0) {
    *hue = 0;
    return;
  }
  double h = 0;
  if (mx == r) {
    h = (g - b) / d;
  } else if (mx == g) {
    h = 2 + (b - r) / d;
  } else {
    h = 4 + (r - g) / d;
  }
  h /= 6;
  if (h < 0) h += 1;
  *hue = h;
}

/// Hue 0..0.15 (orange, tan, brown) or >= 0.95 (red) with saturation > 0.25: skin-like.
bool SkinLike(const cv::Vec3f& bgr) {
  double h = 0, s = 0;
  HueSaturation(bgr, &h, &s);
  return s > 0.25 && (h <= 0.15 || h >= 0.95);
}

// Object palette (BGR, 0..1): no skin hues.
constexpr float kPalette[][3] = {
    {0.75f, 0.35f, 0.15f},  // blue
    {0.45f, 0.15f, 0.08f},  // navy
    {0.25f, 0.60f, 0.20f},  // green
    {0.15f, 0.40f, 0.10f},  // dark green
    {0.60f, 0.20f, 0.45f},  // purple
    {0.55f, 0.55f, 0.12f},  // teal
    {0.50f, 0.50f, 0.50f},  // grey
    {0.88f, 0.88f, 0.88f},  // white
    {0.08f, 0.08f, 0.08f},  // black
    {0.10f, 0.85f, 0.85f},  // saturated yellow
};
constexpr int kPaletteSize = static_cast<int>(sizeof(kPalette) / sizeof(kPalette[0]));

cv::Vec3f RandomObjectColor(SynthRng& rng) {
  const float* base = kPalette[rng.UniformInt(0, kPaletteSize - 1)];
  for (int attempt = 0; attempt < 32; ++attempt) {
    cv::Vec3f c;
    for (int i = 0; i < 3; ++i)
      c[i] = static_cast<float>(std::clamp(base[i] + rng.Uniform(-0.06, 0.06), 0.0, 1.0));
    if (!SkinLike(c)) return c;
  }
  return {base[0], base[1], base[2]};
}

// Category proportions that are not in ObjectSpec::size_m (see docs/synth.md).
constexpr double kMugHandleRadiusM = 0.007;
constexpr double kBottleShoulderRatio = 0.6;  // shoulder semi-height / body radius
constexpr double kBowlRimHalfHeightM = 0.004;
constexpr double kBowlRimLevel = 0.35;  // rim centre above the ellipsoid centre, in semi-heights

/// Bottle proportions from its bounding box: body radius r, total height H.
struct BottleShape {
  double body_r, shoulder_h, neck_r, neck_h, body_h;
};
BottleShape BottleShapeOf(const cv::Vec3d& size_m) {
  BottleShape s;
  s.body_r = 0.5 * std::min(size_m[0], size_m[2]);
  const double height = size_m[1];
  s.shoulder_h = kBottleShoulderRatio * s.body_r;
  s.neck_r = std::clamp(0.012 + 0.004 * (s.body_r - 0.03) / 0.015, 0.012, 0.016);
  s.neck_r = std::min(s.neck_r, 0.5 * s.body_r);
  s.neck_h = std::clamp(0.04 + 0.03 * (height - 0.22) / 0.09, 0.04, 0.07);
  s.neck_h = std::min(s.neck_h, 0.3 * height);
  s.body_h = height - s.shoulder_h - s.neck_h;
  return s;
}

/// Size ranges (full extents, metres) of the category's drawn parameters.
struct Ranges {
  double cup_r[2] = {0.035, 0.045}, cup_h[2] = {0.08, 0.11};
  double mug_r[2] = {0.04, 0.05}, mug_h[2] = {0.085, 0.105}, mug_reach[2] = {0.03, 0.04};
  double box_side[2] = {0.08, 0.16}, box_min_ratio = 0.5;
  double book_w[2] = {0.15, 0.24}, book_h[2] = {0.20, 0.28}, book_t[2] = {0.02, 0.04};
  double bottle_r[2] = {0.03, 0.045}, bottle_h[2] = {0.22, 0.31};
  double bowl_a[2] = {0.07, 0.10}, bowl_b[2] = {0.035, 0.05};
};
constexpr Ranges kRanges;

}  // namespace

std::vector<std::string> ObjectSpec::Validate() const {
  std::vector<std::string> p;
  if (id < 1 || id > 255) p.push_back("object id must be 1..255 (got " + std::to_string(id) + ")");
  if (!Finite(center_m)) p.push_back("object center_m must be finite");
  if (!Finite(size_m) || !(size_m[0] > 0.005 && size_m[1] > 0.005 && size_m[2] > 0.005) ||
      !(size_m[0] <= 1 && size_m[1] <= 1 && size_m[2] <= 1)) {
    p.push_back("object size_m must be within [0.005, 1] m on every axis");
  } else if (category == ObjectCategory::kMug) {
    const double reach = size_m[0] - size_m[2];
    if (!(reach >= 2 * kMugHandleRadiusM + 0.004 && reach <= size_m[2]))
      p.push_back("mug size_m: width - depth (the handle's reach) must be in [0.018 m, depth]");
  } else if (category == ObjectCategory::kBottle) {
    if (!(BottleShapeOf(size_m).body_h > 0.25 * size_m[1]))
      p.push_back("bottle size_m: height must be at least about 1.5 x the width");
  }
  const cv::Matx33d should_be_eye = rotation.t() * rotation;
  if (!(cv::norm(should_be_eye - cv::Matx33d::eye(), cv::NORM_INF) <= 1e-6) ||
      !(cv::determinant(rotation) > 0)) {
    p.push_back("object rotation must be a proper rotation matrix");
  }
  for (int i = 0; i < 3; ++i) {
    if (!(albedo_bgr[i] >= 0.0f && albedo_bgr[i] <= 1.0f)) {
      p.push_back("object albedo_bgr must be within [0, 1]");
      break;
    }
  }
  const int c = static_cast<int>(category);
  if (c < 0 || c >= kObjectCategoryCount) p.push_back("object category out of range");
  return p;
}

ObjectSizeRange ObjectSizeRangeOf(ObjectCategory category) {
  const Ranges& r = kRanges;
  switch (category) {
    case ObjectCategory::kCup:
      return {{2 * r.cup_r[0], r.cup_h[0], 2 * r.cup_r[0]},
              {2 * r.cup_r[1], r.cup_h[1], 2 * r.cup_r[1]}};
    case ObjectCategory::kMug:
      return {{2 * r.mug_r[0] + r.mug_reach[0], r.mug_h[0], 2 * r.mug_r[0]},
              {2 * r.mug_r[1] + r.mug_reach[1], r.mug_h[1], 2 * r.mug_r[1]}};
    case ObjectCategory::kBox:
      return {{r.box_side[0], r.box_side[0], r.box_side[0]},
              {r.box_side[1], r.box_side[1], r.box_side[1]}};
    case ObjectCategory::kBook:
      return {{r.book_w[0], r.book_h[0], r.book_t[0]}, {r.book_w[1], r.book_h[1], r.book_t[1]}};
    case ObjectCategory::kBottle:
      return {{2 * r.bottle_r[0], r.bottle_h[0], 2 * r.bottle_r[0]},
              {2 * r.bottle_r[1], r.bottle_h[1], 2 * r.bottle_r[1]}};
    case ObjectCategory::kBowl:
      return {{2 * r.bowl_a[0], 2 * r.bowl_b[0], 2 * r.bowl_a[0]},
              {2 * r.bowl_a[1], 2 * r.bowl_b[1], 2 * r.bowl_a[1]}};
  }
  throw InvalidArgument("ObjectSizeRangeOf: unknown category");
}

ObjectSpec RandomObjectSpec(ObjectCategory category, SynthRng& rng) {
  const Ranges& r = kRanges;
  const auto draw = [&rng](const double(&range)[2]) { return rng.Uniform(range[0], range[1]); };
  ObjectSpec spec;
  spec.category = category;
  switch (category) {
    case ObjectCategory::kCup: {
      const double radius = draw(r.cup_r);
      spec.size_m = {2 * radius, draw(r.cup_h), 2 * radius};
      break;
    }
    case ObjectCategory::kMug: {
      const double radius = draw(r.mug_r);
      const double height = draw(r.mug_h);
      spec.size_m = {2 * radius + draw(r.mug_reach), height, 2 * radius};
      break;
    }
    case ObjectCategory::kBox: {
      cv::Vec3d s;
      for (int attempt = 0; attempt < 64; ++attempt) {
        s = {draw(r.box_side), draw(r.box_side), draw(r.box_side)};
        if (std::min({s[0], s[1], s[2]}) >= r.box_min_ratio * std::max({s[0], s[1], s[2]})) break;
        s = {0.5 * (s[0] + 0.12), 0.5 * (s[1] + 0.12), 0.5 * (s[2] + 0.12)};  // always passes
      }
      spec.size_m = s;
      break;
    }
    case ObjectCategory::kBook:
      spec.size_m = {draw(r.book_w), draw(r.book_h), draw(r.book_t)};
      break;
    case ObjectCategory::kBottle: {
      const double radius = draw(r.bottle_r);
      spec.size_m = {2 * radius, draw(r.bottle_h), 2 * radius};
      break;
    }
    case ObjectCategory::kBowl: {
      const double a = draw(r.bowl_a);
      spec.size_m = {2 * a, 2 * draw(r.bowl_b), 2 * a};
      break;
    }
  }
  spec.albedo_bgr = RandomObjectColor(rng);
  return spec;
}

std::vector<Primitive> ObjectPrimitives(const ObjectSpec& spec) {
  ThrowIfInvalid(spec.Validate(), "ObjectPrimitives");
  const cv::Matx33d& rot = spec.rotation;
  const auto at = [&](const cv::Vec3d& local) { return spec.center_m + rot * local; };
  const cv::Vec3d& s = spec.size_m;
  std::vector<Primitive> parts;
  const cv::Vec3f shade = spec.albedo_bgr * 0.8f;  // rims, necks: a slightly darker shade
  const cv::Vec3f& body = spec.albedo_bgr;
  switch (spec.category) {
    case ObjectCategory::kCup:
      parts.push_back(
          Primitive::Cylinder(spec.center_m, rot, 0.5 * std::min(s[0], s[2]), 0.5 * s[1])
              .WithAlbedo(body));
      break;
    case ObjectCategory::kMug: {
      // Body on the -x side of the box, the handle's C reaching to +x.
      const double radius = 0.5 * s[2];
      const double reach = s[0] - s[2];
      const double body_x = -0.5 * s[0] + radius;
      const double half_h = 0.5 * s[1];
      parts.push_back(
          Primitive::Cylinder(at({body_x, 0, 0}), rot, radius, half_h).WithAlbedo(body));
      const double rh = kMugHandleRadiusM;
      const double inner_x = body_x + radius - 0.5 * rh;  // the ends sink into the wall
      const double outer_x = body_x + radius + reach - rh;
      const double top_y = -0.55 * half_h, bottom_y = 0.5 * half_h;
      const cv::Vec3d a = at({inner_x, top_y, 0}), b = at({outer_x, top_y + 0.25 * rh, 0});
      const cv::Vec3d c = at({outer_x, bottom_y - 0.25 * rh, 0}), d = at({inner_x, bottom_y, 0});
      parts.push_back(Primitive::Capsule(a, b, rh).WithAlbedo(body));
      parts.push_back(Primitive::Capsule(b, c, rh).WithAlbedo(body));
      parts.push_back(Primitive::Capsule(c, d, rh).WithAlbedo(body));
      break;
    }
    case ObjectCategory::kBox:
    case ObjectCategory::kBook:
      parts.push_back(Primitive::Box(spec.center_m, rot, 0.5 * s).WithAlbedo(body));
      break;
    case ObjectCategory::kBottle: {
      const BottleShape b = BottleShapeOf(s);
      const double bottom = 0.5 * s[1];  // local +y is down
      const double body_top = bottom - b.body_h;
      parts.push_back(
          Primitive::Cylinder(at({0, bottom - 0.5 * b.body_h, 0}), rot, b.body_r, 0.5 * b.body_h)
              .WithAlbedo(body));
      parts.push_back(
          Primitive::Ellipsoid(at({0, body_top, 0}), rot, {b.body_r, b.shoulder_h, b.body_r})
              .WithAlbedo(body));
      // The neck starts inside the shoulder and ends at the top of the box.
      const double neck_bottom = body_top - 0.5 * b.shoulder_h;
      const double neck_top = -0.5 * s[1];
      parts.push_back(Primitive::Cylinder(at({0, 0.5 * (neck_bottom + neck_top), 0}), rot, b.neck_r,
                                          0.5 * (neck_bottom - neck_top))
                          .WithAlbedo(shade));
      break;
    }
    case ObjectCategory::kBowl: {
      const double a = 0.5 * std::min(s[0], s[2]);
      const double half_h = 0.5 * s[1];
      parts.push_back(Primitive::Ellipsoid(spec.center_m, rot, {a, half_h, a}).WithAlbedo(body));
      // A thin rim ring in the upper part, just proud of the ellipsoid's surface there.
      const double level = kBowlRimLevel;
      const double rim_r = std::min(a, a * std::sqrt(1 - level * level) + 0.004);
      parts.push_back(Primitive::Cylinder(at({0, -level * half_h, 0}), rot, rim_r,
                                          std::min(kBowlRimHalfHeightM, 0.2 * half_h))
                          .WithAlbedo(shade));
      break;
    }
  }
  for (Primitive& p : parts) {
    p = p.WithLabels(0, 0).WithObject(spec.id);
  }
  return parts;
}

double ObjectSignedDistance(const ObjectSpec& spec, const cv::Vec3d& point_m) {
  double d = std::numeric_limits<double>::infinity();
  for (const Primitive& p : ObjectPrimitives(spec)) d = std::min(d, SignedDistance(p, point_m));
  return d;
}

void AddObject(Scene& scene, const ObjectSpec& spec, int held_by_hand_id) {
  if (held_by_hand_id < 0 || held_by_hand_id > 255) {
    throw InvalidArgument("AddObject: held_by_hand_id must be 0..255 (got " +
                          std::to_string(held_by_hand_id) + ")");
  }
  for (const Primitive& p : ObjectPrimitives(spec)) scene.primitives.push_back(p);
  scene.objects.push_back({spec, held_by_hand_id});
}

}  // namespace rgbdhand
