#include "rgbdhand/synth_render.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>

#include "rgbdhand/error.h"
#include "rgbdhand/synth_random.h"
#include "synth/intersect.h"

namespace rgbdhand {

namespace {

constexpr double kPi = 3.14159265358979323846;
/// Primitives reaching nearer than this to the camera plane are rasterised over the whole image.
constexpr double kNearPlaneM = 0.02;

struct PixelRange {
  int row0 = 0, row1 = 0, col0 = 0, col1 = 0;  // half-open
  bool empty() const { return row0 >= row1 || col0 >= col1; }
};

/// Corners of a box that contains the primitive (nullopt for planes).
std::optional<std::array<cv::Vec3d, 8>> BoundingCorners(const Primitive& p) {
  cv::Vec3d center = p.center_m;
  cv::Matx33d axes = p.rotation;
  cv::Vec3d half;
  switch (p.shape) {
    case PrimitiveShape::kSphere:
      axes = cv::Matx33d::eye();
      half = {p.radius_m, p.radius_m, p.radius_m};
      break;
    case PrimitiveShape::kEllipsoid:
    case PrimitiveShape::kBox:
      half = p.size_m;
      break;
    case PrimitiveShape::kCylinder:
      half = {p.radius_m, p.half_height_m, p.radius_m};
      break;
    case PrimitiveShape::kCapsule: {
      axes = cv::Matx33d::eye();
      center = 0.5 * (p.center_m + p.end_m);
      const cv::Vec3d d = 0.5 * (p.end_m - p.center_m);
      half = {std::abs(d[0]) + p.radius_m, std::abs(d[1]) + p.radius_m,
              std::abs(d[2]) + p.radius_m};
      break;
    }
    case PrimitiveShape::kPlane:
      return std::nullopt;
  }
  std::array<cv::Vec3d, 8> corners;
  for (int i = 0; i < 8; ++i) {
    const cv::Vec3d local((i & 1) ? half[0] : -half[0], (i & 2) ? half[1] : -half[1],
                          (i & 4) ? half[2] : -half[2]);
    corners[i] = center + axes * local;
  }
  return corners;
}

/// Pixels whose rays may hit the primitive: the bounding box of its projected bounding corners.
PixelRange ProjectedRange(const Primitive& p, const CameraIntrinsics& k) {
  const PixelRange full{0, k.height, 0, k.width};
  const auto corners = BoundingCorners(p);
  if (!corners) return full;
  double x_min = std::numeric_limits<double>::infinity(), x_max = -x_min, y_min = x_min,
         y_max = -x_min;
  bool any_in_front = false;
  for (const cv::Vec3d& c : *corners) {
    if (c[2] < kNearPlaneM) {
      if (c[2] > 0) any_in_front = true;
      x_min = -std::numeric_limits<double>::infinity();
      continue;
    }
    any_in_front = true;
    x_min = std::min(x_min, c[0] / c[2]);
    x_max = std::max(x_max, c[0] / c[2]);
    y_min = std::min(y_min, c[1] / c[2]);
    y_max = std::max(y_max, c[1] / c[2]);
  }
  if (!any_in_front) return {};
  if (!std::isfinite(x_min)) return full;  // reaches behind the near plane: test every pixel
  PixelRange out;
  out.col0 = static_cast<int>(
      std::clamp(std::floor(k.fx * x_min + k.cx) - 1, 0.0, static_cast<double>(k.width)));
  out.col1 = static_cast<int>(
      std::clamp(std::ceil(k.fx * x_max + k.cx) + 2, 0.0, static_cast<double>(k.width)));
  out.row0 = static_cast<int>(
      std::clamp(std::floor(k.fy * y_min + k.cy) - 1, 0.0, static_cast<double>(k.height)));
  out.row1 = static_cast<int>(
      std::clamp(std::ceil(k.fy * y_max + k.cy) + 2, 0.0, static_cast<double>(k.height)));
  return out;
}

/// Raster target: image rows [row0, row1) in buffers whose rows are `stride` elements apart.
struct Target {
  int row0 = 0;
  int row1 = 0;
  double* z = nullptr;
  int* id = nullptr;
  size_t stride = 0;
  double* ZRow(int row) const { return z + static_cast<size_t>(row - row0) * stride; }
  int* IdRow(int row) const { return id + static_cast<size_t>(row - row0) * stride; }
};

/// A plane is in front of the camera on one side of a line in the image: per row, only the columns
/// where n.d has the sign of n.p0 are intersected.
void RasterPlane(const internal::PreparedPrimitive& q, const CameraIntrinsics& k,
                 const std::vector<double>& xs, const std::vector<double>& ys, const Target& t,
                 int index) {
  const double w = q.k0;          // n . p0
  if (w == 0) return;             // the plane passes through the camera: seen edge-on
  const double a = q.c.x / k.fx;  // n.d = a * col + b(row)
  for (int row = t.row0; row < t.row1; ++row) {
    const double b = q.c.x * (-k.cx / k.fx) + q.c.y * ys[row] + q.c.z;
    int col0 = 0, col1 = k.width;
    if (std::abs(a) < 1e-300) {
      if (b * w <= 0) continue;
    } else {
      const double root = -b / a;  // need (a col + b) w > 0
      if ((a > 0) == (w > 0)) {
        col0 = static_cast<int>(std::clamp(std::floor(root), 0.0, static_cast<double>(k.width)));
      } else {
        col1 = static_cast<int>(std::clamp(std::ceil(root) + 1, 0.0, static_cast<double>(k.width)));
      }
    }
    double* z = t.ZRow(row);
    int* id = t.IdRow(row);
    for (int col = col0; col < col1; ++col) {
      const double nd = q.c.x * xs[col] + q.c.y * ys[row] + q.c.z;
      if (nd * w <= 0) continue;
      const double hit = w / nd;
      if (hit < z[col]) {
        z[col] = hit;
        id[col] = index;
      }
    }
  }
}

template <class Kernel>
void RasterLoop(const internal::PreparedPrimitive& q, const PixelRange& range,
                const std::vector<double>& xs, const std::vector<double>& ys, const Target& t,
                int index, Kernel kernel) {
  const int row0 = std::max(range.row0, t.row0);
  const int row1 = std::min(range.row1, t.row1);
  for (int row = row0; row < row1; ++row) {
    double* z = t.ZRow(row);
    int* id = t.IdRow(row);
    const double y = ys[row];
    for (int col = range.col0; col < range.col1; ++col) {
      const double hit = kernel(q, internal::V3{xs[col], y, 1.0});
      if (hit < z[col]) {
        z[col] = hit;
        id[col] = index;
      }
    }
  }
}

/// A scene prepared for rasterising into one camera.
class Rasterizer {
 public:
  Rasterizer(const Scene& scene, const CameraIntrinsics& k) : k_(k), xs_(k.width), ys_(k.height) {
    for (int col = 0; col < k.width; ++col) xs_[col] = (col - k.cx) / k.fx;
    for (int row = 0; row < k.height; ++row) ys_[row] = (row - k.cy) / k.fy;
    for (const Primitive& p : scene.primitives) {
      prepared_.push_back(internal::Prepare(p));
      ranges_.push_back(ProjectedRange(p, k));
    }
  }

  /// Fills the target rows with the nearest hit (kNoHit / -1 where nothing is hit).
  void Rasterize(const Target& t) const {
    for (int row = t.row0; row < t.row1; ++row) {
      std::fill_n(t.ZRow(row), k_.width, internal::kNoHit);
      std::fill_n(t.IdRow(row), k_.width, -1);
    }
    for (size_t i = 0; i < prepared_.size(); ++i) {
      const PixelRange& range = ranges_[i];
      if (range.empty() || range.row1 <= t.row0 || range.row0 >= t.row1) continue;
      const internal::PreparedPrimitive& q = prepared_[i];
      const int index = static_cast<int>(i);
      using internal::PreparedPrimitive;
      using internal::V3;
      switch (q.shape) {
        case PrimitiveShape::kSphere:
          RasterLoop(q, range, xs_, ys_, t, index, [](const PreparedPrimitive& pq, const V3& d) {
            return internal::IntersectSphere(pq, d);
          });
          break;
        case PrimitiveShape::kEllipsoid:
          RasterLoop(q, range, xs_, ys_, t, index, [](const PreparedPrimitive& pq, const V3& d) {
            return internal::IntersectEllipsoid(pq, d);
          });
          break;
        case PrimitiveShape::kCapsule:
          RasterLoop(q, range, xs_, ys_, t, index, [](const PreparedPrimitive& pq, const V3& d) {
            return internal::IntersectCapsule(pq, d);
          });
          break;
        case PrimitiveShape::kBox:
          RasterLoop(q, range, xs_, ys_, t, index, [](const PreparedPrimitive& pq, const V3& d) {
            return internal::IntersectBox(pq, d);
          });
          break;
        case PrimitiveShape::kCylinder:
          RasterLoop(q, range, xs_, ys_, t, index, [](const PreparedPrimitive& pq, const V3& d) {
            return internal::IntersectCylinder(pq, d);
          });
          break;
        case PrimitiveShape::kPlane:
          RasterPlane(q, k_, xs_, ys_, t, index);
          break;
      }
    }
    for (int row = t.row0; row < t.row1; ++row) {
      double* z = t.ZRow(row);
      for (int col = 0; col < k_.width; ++col) {
        if (!(z[col] < internal::kNoHit)) z[col] = 0;
      }
    }
  }

 private:
  CameraIntrinsics k_;
  std::vector<double> xs_;
  std::vector<double> ys_;
  std::vector<internal::PreparedPrimitive> prepared_;
  std::vector<PixelRange> ranges_;
};

/// Lambertian shading of rasterised rows.
class Shader {
 public:
  Shader(const Scene& scene, const CameraIntrinsics& k)
      : k_(k), n_(static_cast<int>(scene.primitives.size())) {
    const Lighting& light = scene.lighting;
    l_ = internal::ToV3(light.direction_to_light / cv::norm(light.direction_to_light));
    ambient_ = static_cast<float>(light.ambient);
    for (int ch = 0; ch < 3; ++ch) {
      background_[ch] = cv::saturate_cast<uchar>(255.0 * scene.background_bgr[ch] *
                                                 light.color_gain_bgr[ch] * light.brightness);
    }
    lit_.resize(n_);
    prep_.resize(n_);
    flat_.resize(n_);
    is_plane_.assign(n_, 0);
    for (int i = 0; i < n_; ++i) {
      const Primitive& p = scene.primitives[i];
      for (int ch = 0; ch < 3; ++ch) {
        lit_[i][ch] = static_cast<float>(255.0 * p.albedo_bgr[ch] * light.color_gain_bgr[ch] *
                                         light.brightness);
      }
      prep_[i] = internal::PrepareNormal(p);
      if (p.shape == PrimitiveShape::kPlane) {
        // A plane under a directional light has one shade. It faces the camera (the origin).
        internal::V3 n = prep_[i].c;
        if (Dot(n, internal::ToV3(p.center_m)) > 0) n = internal::Neg(n);
        is_plane_[i] = 1;
        flat_[i] = Shade(i, n);
      }
    }
  }

  void Row(int row, const double* z, const int* id, cv::Vec3b* out) const {
    const double y = (row - k_.cy) / k_.fy;
    for (int col = 0; col < k_.width; ++col) {
      const int i = id[col];
      if (i < 0 || i >= n_) {
        out[col] = background_;
      } else if (is_plane_[i]) {
        out[col] = flat_[i];
      } else {
        const internal::V3 p{z[col] * (col - k_.cx) / k_.fx, z[col] * y, z[col]};
        internal::V3 n = internal::FastNormal(prep_[i], p);
        if (Dot(n, p) > 0) n = internal::Neg(n);
        out[col] = Shade(i, n);
      }
    }
  }

 private:
  cv::Vec3b Shade(int i, const internal::V3& n) const {
    const float diffuse = static_cast<float>(std::max(0.0, Dot(n, l_)));
    const float s = ambient_ + (1.0f - ambient_) * diffuse;
    const cv::Vec3f& c = lit_[i];
    return {cv::saturate_cast<uchar>(c[0] * s), cv::saturate_cast<uchar>(c[1] * s),
            cv::saturate_cast<uchar>(c[2] * s)};
  }

  CameraIntrinsics k_;
  int n_ = 0;
  internal::V3 l_;
  float ambient_ = 0;
  cv::Vec3b background_;
  std::vector<cv::Vec3f> lit_;
  std::vector<internal::NormalPrep> prep_;
  std::vector<cv::Vec3b> flat_;
  std::vector<char> is_plane_;
};

std::vector<uchar> LabelTable(const Scene& scene, LabelKind kind) {
  std::vector<uchar> label(scene.primitives.size());
  for (size_t i = 0; i < label.size(); ++i) {
    const Primitive& p = scene.primitives[i];
    const int value = kind == LabelKind::kHand     ? p.hand_id
                      : kind == LabelKind::kPerson ? p.person_id
                                                   : p.object_id;
    label[i] = static_cast<uchar>(std::clamp(value, 0, 255));
  }
  return label;
}

void LabelRow(const std::vector<uchar>& label, const int* id, int width, uchar* out) {
  const int n = static_cast<int>(label.size());
  for (int col = 0; col < width; ++col)
    out[col] = (id[col] >= 0 && id[col] < n) ? label[id[col]] : 0;
}

void CheckIntrinsics(const CameraIntrinsics& k, const std::string& where) {
  ThrowIfInvalid(k.Validate("intrinsics"), where);
}

/// Rows per band of the banded colour renderer: small enough for the z-buffer to stay in cache.
constexpr int kBandRows = 32;

}  // namespace

std::vector<std::string> Lighting::Validate() const {
  std::vector<std::string> problems;
  if (!(cv::norm(direction_to_light) > 0))
    problems.push_back("lighting.direction_to_light must be non-zero");
  if (!(ambient >= 0 && ambient <= 1)) problems.push_back("lighting.ambient must be in [0, 1]");
  if (!(brightness > 0 && brightness < 100))
    problems.push_back("lighting.brightness must be in (0, 100)");
  for (int i = 0; i < 3; ++i) {
    if (!(color_gain_bgr[i] >= 0 && color_gain_bgr[i] < 100)) {
      problems.push_back("lighting.color_gain_bgr must be in [0, 100)");
      break;
    }
  }
  return problems;
}

cv::Vec3f LightColorGain(double kelvin) {
  // Piecewise-linear table of black-body colour (normalised to green = 1), coarse but monotonic.
  struct Entry {
    double k;
    float b, g, r;
  };
  static constexpr Entry kTable[] = {{2000, 0.25f, 1.0f, 1.65f}, {2700, 0.45f, 1.0f, 1.45f},
                                     {3500, 0.62f, 1.0f, 1.28f}, {4500, 0.80f, 1.0f, 1.13f},
                                     {5500, 0.93f, 1.0f, 1.04f}, {6500, 1.02f, 1.0f, 0.97f},
                                     {8000, 1.15f, 1.0f, 0.90f}, {10000, 1.28f, 1.0f, 0.85f}};
  const double kk = std::clamp(kelvin, kTable[0].k, kTable[7].k);
  for (int i = 0; i < 7; ++i) {
    if (kk <= kTable[i + 1].k) {
      const float t = static_cast<float>((kk - kTable[i].k) / (kTable[i + 1].k - kTable[i].k));
      const Entry& a = kTable[i];
      const Entry& b = kTable[i + 1];
      return {a.b + t * (b.b - a.b), a.g + t * (b.g - a.g), a.r + t * (b.r - a.r)};
    }
  }
  return {kTable[7].b, kTable[7].g, kTable[7].r};
}

cv::Vec3f SkinAlbedo(double tone) {
  // Reference tones from very light to very dark (sRGB-ish values / 255, stored BGR).
  static constexpr float kTones[5][3] = {{0.78f, 0.86f, 0.98f},
                                         {0.62f, 0.74f, 0.91f},
                                         {0.41f, 0.57f, 0.78f},
                                         {0.22f, 0.33f, 0.55f},
                                         {0.12f, 0.17f, 0.29f}};
  const double t = std::clamp(tone, 0.0, 1.0) * 4.0;
  const int i = std::min(3, static_cast<int>(t));
  const float f = static_cast<float>(t - i);
  return {kTones[i][0] + f * (kTones[i + 1][0] - kTones[i][0]),
          kTones[i][1] + f * (kTones[i + 1][1] - kTones[i][1]),
          kTones[i][2] + f * (kTones[i + 1][2] - kTones[i][2])};
}

void Scene::AddHand(const SceneHand& hand, const cv::Vec3f& skin_bgr) {
  for (const Primitive& part : hand.geometry.parts) {
    primitives.push_back(part.WithLabels(hand.id, hand.person_id).WithAlbedo(skin_bgr));
  }
  hands.push_back(hand);
}

std::vector<std::string> Scene::Validate() const {
  std::vector<std::string> problems = lighting.Validate();
  for (size_t i = 0; i < primitives.size(); ++i) {
    for (const std::string& p : primitives[i].Validate())
      problems.push_back("primitive " + std::to_string(i) + ": " + p);
  }
  for (const SceneHand& h : hands) {
    if (h.id < 1 || h.id > 255)
      problems.push_back("hand id must be 1..255 (got " + std::to_string(h.id) + ")");
  }
  for (const SceneObject& o : objects) {
    for (const std::string& p : o.spec.Validate())
      problems.push_back("object " + std::to_string(o.spec.id) + ": " + p);
    if (o.hand_id < 0 || o.hand_id > 255)
      problems.push_back("object hand_id must be 0..255 (got " + std::to_string(o.hand_id) + ")");
  }
  return problems;
}

Scene TransformScene(const Scene& scene, const Extrinsics& e) {
  Scene out = scene;
  for (Primitive& p : out.primitives) p = p.Transformed(e);
  out.lighting.direction_to_light = e.rotation * scene.lighting.direction_to_light;
  const auto point = [&](cv::Vec3d& v) { v = e.rotation * v + e.translation_m; };
  const auto dir = [&](cv::Vec3d& v) { v = e.rotation * v; };
  for (SceneHand& h : out.hands) {
    HandGeometry& g = h.geometry;
    for (Primitive& p : g.parts) p = p.Transformed(e);
    point(g.palm_center_m);
    point(g.wrist_m);
    dir(g.palm_normal);
    dir(g.forearm_direction);
    for (int f = 0; f < kFingerCount; ++f) {
      point(g.tip_center_m[f]);
      point(g.tip_m[f]);
      dir(g.distal_direction[f]);
    }
  }
  for (SceneObject& o : out.objects) {
    point(o.spec.center_m);
    o.spec.rotation = e.rotation * o.spec.rotation;
  }
  return out;
}

RenderedView RasterizeScene(const Scene& scene, const CameraIntrinsics& k) {
  CheckIntrinsics(k, "RasterizeScene");
  ThrowIfInvalid(scene.Validate(), "RasterizeScene: scene");
  RenderedView view;
  view.z_m.create(k.height, k.width, CV_64FC1);
  view.primitive.create(k.height, k.width, CV_32SC1);
  const Rasterizer rasterizer(scene, k);
  rasterizer.Rasterize({0, k.height, view.z_m.ptr<double>(0), view.primitive.ptr<int>(0),
                        static_cast<size_t>(k.width)});
  return view;
}

namespace {

void CheckView(const RenderedView& view, const CameraIntrinsics& k, const std::string& where) {
  if (view.z_m.type() != CV_64FC1 || view.primitive.type() != CV_32SC1 ||
      view.z_m.size() != view.primitive.size()) {
    throw InvalidArgument(where +
                          ": view must hold CV_64FC1 z_m and CV_32SC1 primitive of one size");
  }
  if (view.z_m.size() != k.size())
    throw InvalidArgument(where + ": view size differs from the intrinsics' size");
}

}  // namespace

cv::Mat ShadeColor(const Scene& scene, const RenderedView& view, const CameraIntrinsics& k) {
  CheckIntrinsics(k, "ShadeColor");
  CheckView(view, k, "ShadeColor");
  ThrowIfInvalid(scene.lighting.Validate(), "ShadeColor");
  const Shader shader(scene, k);
  cv::Mat out(k.height, k.width, CV_8UC3);
  for (int row = 0; row < k.height; ++row) {
    shader.Row(row, view.z_m.ptr<double>(row), view.primitive.ptr<int>(row),
               out.ptr<cv::Vec3b>(row));
  }
  return out;
}

cv::Mat LabelImage(const Scene& scene, const RenderedView& view, LabelKind kind) {
  if (view.primitive.type() != CV_32SC1)
    throw InvalidArgument("LabelImage: view.primitive must be CV_32SC1");
  const std::vector<uchar> label = LabelTable(scene, kind);
  cv::Mat out(view.primitive.size(), CV_8UC1);
  for (int row = 0; row < out.rows; ++row)
    LabelRow(label, view.primitive.ptr<int>(row), out.cols, out.ptr<uchar>(row));
  return out;
}

ColorRender RenderColor(const Scene& scene, const CameraIntrinsics& k) {
  CheckIntrinsics(k, "RenderColor");
  ThrowIfInvalid(scene.Validate(), "RenderColor: scene");
  const Rasterizer rasterizer(scene, k);
  const Shader shader(scene, k);
  const std::vector<uchar> hand_label = LabelTable(scene, LabelKind::kHand);
  const std::vector<uchar> person_label = LabelTable(scene, LabelKind::kPerson);
  const std::vector<uchar> object_label = LabelTable(scene, LabelKind::kObject);
  ColorRender out;
  out.color.create(k.height, k.width, CV_8UC3);
  out.hand_mask.create(k.height, k.width, CV_8UC1);
  out.person_mask.create(k.height, k.width, CV_8UC1);
  out.object_mask.create(k.height, k.width, CV_8UC1);
  const size_t band = static_cast<size_t>(kBandRows) * k.width;
  std::vector<double> z(band);
  std::vector<int> id(band);
  for (int row0 = 0; row0 < k.height; row0 += kBandRows) {
    const Target t{row0, std::min(row0 + kBandRows, k.height), z.data(), id.data(),
                   static_cast<size_t>(k.width)};
    rasterizer.Rasterize(t);
    for (int row = t.row0; row < t.row1; ++row) {
      shader.Row(row, t.ZRow(row), t.IdRow(row), out.color.ptr<cv::Vec3b>(row));
      LabelRow(hand_label, t.IdRow(row), k.width, out.hand_mask.ptr<uchar>(row));
      LabelRow(person_label, t.IdRow(row), k.width, out.person_mask.ptr<uchar>(row));
      LabelRow(object_label, t.IdRow(row), k.width, out.object_mask.ptr<uchar>(row));
    }
  }
  return out;
}
std::vector<std::string> DepthNoiseParams::Validate() const {
  std::vector<std::string> problems;
  const auto prob = [&](double v, const char* name) {
    if (!(v >= 0 && v <= 1))
      problems.push_back(std::string("noise.") + name + " must be in [0, 1]");
  };
  if (!(axial_sigma0_m >= 0 && axial_sigma0_m < 1))
    problems.push_back("noise.axial_sigma0_m must be in [0, 1)");
  if (!(axial_sigma_z2 >= 0 && axial_sigma_z2 < 1))
    problems.push_back("noise.axial_sigma_z2 must be in [0, 1)");
  if (!(grazing_start_deg >= 0 && grazing_start_deg <= 90))
    problems.push_back("noise.grazing_start_deg must be in [0, 90]");
  if (!(grazing_end_deg >= grazing_start_deg && grazing_end_deg <= 90)) {
    problems.push_back("noise.grazing_end_deg must be in [grazing_start_deg, 90]");
  }
  if (!(edge_jump_m > 0)) problems.push_back("noise.edge_jump_m must be > 0");
  prob(edge_hole_probability, "edge_hole_probability");
  prob(edge_flying_probability, "edge_flying_probability");
  if (!(edge_hole_probability + edge_flying_probability <= 1)) {
    problems.push_back("noise.edge_hole_probability + edge_flying_probability must be <= 1");
  }
  prob(dropout_probability, "dropout_probability");
  if (!(min_range_m >= 0)) problems.push_back("noise.min_range_m must be >= 0");
  if (!(max_range_m > min_range_m)) problems.push_back("noise.max_range_m must be > min_range_m");
  return problems;
}

DepthNoiseParams Kinect2Noise() { return DepthNoiseParams{}; }

DepthNoiseParams NoDepthNoise() {
  DepthNoiseParams p;
  p.enabled = false;
  return p;
}

cv::Mat MakeDepthImage(const Scene& scene, const RenderedView& view, const CameraIntrinsics& k,
                       double depth_unit_m, const DepthNoiseParams& noise, uint64_t seed) {
  CheckIntrinsics(k, "MakeDepthImage");
  CheckView(view, k, "MakeDepthImage");
  ThrowIfInvalid(noise.Validate(), "MakeDepthImage");
  if (!(depth_unit_m > 0 && depth_unit_m < 1)) {
    throw InvalidArgument("MakeDepthImage: depth_unit_m must be in (0, 1) (got " +
                          std::to_string(depth_unit_m) + ")");
  }
  const double inv_unit = 1.0 / depth_unit_m;
  const auto quantise = [inv_unit](double z_m) -> uint16_t {
    const double u = std::round(z_m * inv_unit);
    return (u >= 1 && u <= 65535) ? static_cast<uint16_t>(u) : 0;
  };
  cv::Mat out(k.height, k.width, CV_16UC1, cv::Scalar(0));
  if (!noise.enabled) {
    for (int row = 0; row < k.height; ++row) {
      const double* z = view.z_m.ptr<double>(row);
      uint16_t* o = out.ptr<uint16_t>(row);
      for (int col = 0; col < k.width; ++col) o[col] = z[col] > 0 ? quantise(z[col]) : 0;
    }
    return out;
  }
  SynthRng rng(SynthRng::Mix(seed) ^ 0xD1B54A32D192ED03ULL);
  const int n_prims = static_cast<int>(scene.primitives.size());
  std::vector<internal::NormalPrep> prep(n_prims);
  for (int i = 0; i < n_prims; ++i) prep[i] = internal::PrepareNormal(scene.primitives[i]);
  const double cos_start = std::cos(noise.grazing_start_deg * kPi / 180.0);
  const double cos_end = std::cos(noise.grazing_end_deg * kPi / 180.0);
  const double edge_any = noise.edge_hole_probability + noise.edge_flying_probability;
  for (int row = 0; row < k.height; ++row) {
    const double* z_up = view.z_m.ptr<double>(std::max(row - 1, 0));
    const double* z = view.z_m.ptr<double>(row);
    const double* z_down = view.z_m.ptr<double>(std::min(row + 1, k.height - 1));
    const int* id = view.primitive.ptr<int>(row);
    uint16_t* o = out.ptr<uint16_t>(row);
    const double y = (row - k.cy) / k.fy;
    for (int col = 0; col < k.width; ++col) {
      const double z0 = z[col];
      if (!(z0 > 0)) continue;
      if (z0 < noise.min_range_m || z0 > noise.max_range_m) continue;
      if (rng.Uniform() < noise.dropout_probability) continue;
      // Depth discontinuity: the neighbour with the largest step (nothing hit counts as a step).
      double far_z = z0;
      bool edge = false;
      bool edge_to_nothing = false;
      const double neighbours[4] = {col > 0 ? z[col - 1] : z0, col + 1 < k.width ? z[col + 1] : z0,
                                    z_up[col], z_down[col]};
      for (double zn : neighbours) {
        if (!(zn > 0)) {
          edge = edge_to_nothing = true;
        } else if (std::abs(zn - z0) > noise.edge_jump_m) {
          edge = true;
          if (std::abs(zn - z0) > std::abs(far_z - z0)) far_z = zn;
        }
      }
      double z_meas = z0;
      if (edge) {
        const double u = rng.Uniform();
        if (u < noise.edge_hole_probability) continue;
        if (u < edge_any) {
          if (edge_to_nothing && far_z == z0) continue;
          z_meas = z0 + rng.Uniform(0.1, 0.9) * (far_z - z0);
        }
      }
      // Grazing incidence.
      const int i = id[col];
      if (i >= 0 && i < n_prims && noise.grazing_start_deg < 90) {
        const internal::V3 p{z0 * (col - k.cx) / k.fx, z0 * y, z0};
        const internal::V3 n = internal::FastNormal(prep[i], p);
        const double cos_inc = std::abs(Dot(n, p)) / std::sqrt(Dot(p, p));
        if (cos_inc < cos_start) {
          const double loss =
              cos_start > cos_end
                  ? std::clamp((cos_start - cos_inc) / (cos_start - cos_end), 0.0, 1.0)
                  : 1.0;
          if (rng.Uniform() < loss) continue;
        }
      }
      const double sigma = noise.axial_sigma0_m + noise.axial_sigma_z2 * z_meas * z_meas;
      o[col] = quantise(z_meas + sigma * rng.Normal());
    }
  }
  return out;
}

}  // namespace rgbdhand
