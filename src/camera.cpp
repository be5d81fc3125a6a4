#include "rgbdhand/camera.h"

#include <cmath>
#include <limits>
#include <sstream>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "internal/check.h"
#include "rgbdhand/error.h"

namespace rgbdhand {
namespace {

constexpr int kMaxImageSide = 16384;

bool Finite(double v) { return std::isfinite(v); }

std::string Num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace

bool CameraIntrinsics::HasDistortion() const {
  for (double d : distortion) {
    if (d != 0.0) return true;
  }
  return false;
}

std::vector<std::string> CameraIntrinsics::Validate(const std::string& name) const {
  std::vector<std::string> p;
  if (!(Finite(fx) && fx > 0)) p.push_back(name + ".fx must be > 0 (got " + Num(fx) + ")");
  if (!(Finite(fy) && fy > 0)) p.push_back(name + ".fy must be > 0 (got " + Num(fy) + ")");
  if (width <= 0 || width > kMaxImageSide) {
    p.push_back(name + ".width must be in 1.." + std::to_string(kMaxImageSide) + " (got " +
                std::to_string(width) + ")");
  }
  if (height <= 0 || height > kMaxImageSide) {
    p.push_back(name + ".height must be in 1.." + std::to_string(kMaxImageSide) + " (got " +
                std::to_string(height) + ")");
  }
  if (!(Finite(cx) && cx >= 0 && cx <= width)) {
    p.push_back(name + ".cx must lie in [0, width] (got " + Num(cx) + ")");
  }
  if (!(Finite(cy) && cy >= 0 && cy <= height)) {
    p.push_back(name + ".cy must lie in [0, height] (got " + Num(cy) + ")");
  }
  for (double d : distortion) {
    if (!Finite(d)) {
      p.push_back(name + ".distortion must be finite");
      break;
    }
  }
  return p;
}

std::vector<std::string> Extrinsics::Validate() const {
  std::vector<std::string> p;
  for (int i = 0; i < 9; ++i) {
    if (!Finite(rotation.val[i])) {
      p.push_back("depth_to_color.rotation must be finite");
      return p;
    }
  }
  const cv::Matx33d should_be_identity = rotation.t() * rotation;
  const double err = cv::norm(should_be_identity - cv::Matx33d::eye(), cv::NORM_INF);
  if (err > 1e-3) {
    p.push_back("depth_to_color.rotation must be orthonormal (|R^T R - I| = " + Num(err) + ")");
  } else if (cv::determinant(rotation) < 0) {
    p.push_back("depth_to_color.rotation must have determinant +1 (got a reflection)");
  }
  for (int i = 0; i < 3; ++i) {
    if (!Finite(translation_m[i]) || std::abs(translation_m[i]) > 10.0) {
      p.push_back("depth_to_color.translation_m must be finite and within 10 m (got " +
                  Num(translation_m[i]) + ")");
      break;
    }
  }
  return p;
}

bool Extrinsics::IsIdentity() const {
  return rotation == cv::Matx33d::eye() && translation_m == cv::Vec3d(0, 0, 0);
}

std::vector<std::string> RgbdCalibration::Validate() const {
  std::vector<std::string> p = depth.Validate("depth");
  for (auto& m : color.Validate("color")) p.push_back(std::move(m));
  for (auto& m : depth_to_color.Validate()) p.push_back(std::move(m));
  if (!(Finite(depth_unit_m) && depth_unit_m > 0 && depth_unit_m <= 1.0)) {
    p.push_back("depth_unit_m must be in (0, 1] metres (got " + Num(depth_unit_m) + ")");
  }
  return p;
}

// ---- Presets ------------------------------------------------------------------------------------

std::string ToString(CameraPreset preset) {
  switch (preset) {
    case CameraPreset::kKinectV1: return "kinect_v1";
    case CameraPreset::kKinectV2: return "kinect_v2";
    case CameraPreset::kTumFr1: return "tum_fr1";
    case CameraPreset::kTumFr2: return "tum_fr2";
    case CameraPreset::kTumFr3: return "tum_fr3";
  }
  return "unknown";
}

std::vector<std::string> CameraPresetNames() {
  return {"kinect_v1", "kinect_v2", "tum_fr1", "tum_fr2", "tum_fr3"};
}

std::optional<CameraPreset> CameraPresetFromString(std::string_view name) {
  for (CameraPreset p : {CameraPreset::kKinectV1, CameraPreset::kKinectV2, CameraPreset::kTumFr1,
                         CameraPreset::kTumFr2, CameraPreset::kTumFr3}) {
    if (name == ToString(p)) return p;
  }
  return std::nullopt;
}

RgbdCalibration PresetCalibration(CameraPreset preset) {
  RgbdCalibration c;
  c.name = ToString(preset);
  switch (preset) {
    case CameraPreset::kKinectV1:
      // N. Burrus, "Kinect calibration" (RGBDemo), the most widely reused Kinect v1 calibration.
      // Distortion is left at zero: the Kinect v1's residual distortion is small and the pinhole
      // values alone are what OpenNI-era pipelines used.
      c.depth = {594.21434211923247, 591.04053696870778, 339.30780975300314, 242.73913761751615,
                 640, 480, {}};
      c.color = {529.21508098293293, 525.56393630057437, 328.94272028759258, 267.48068171871557,
                 640, 480, {}};
      c.depth_to_color.rotation = {0.99984628826577793,  0.0012635359098409581, -0.017487233004436643,
                                   -0.0014779096108364480, 0.99992385683542895, -0.012251380107679535,
                                   0.017470421412464927,  0.012275341476520762, 0.99977202419716948};
      c.depth_to_color.translation_m = {0.019985242312092553, -0.00074423738761617583,
                                        -0.010916736334336222};
      c.depth_unit_m = 0.001;
      break;
    case CameraPreset::kKinectV2:
      // libfreenect2's default IR and colour camera parameters (Freenect2Device::IrCameraParams /
      // ColorCameraParams as commonly read from a device); the colour camera sits about 52 mm from
      // the IR camera along x (libfreenect2's registration uses the same baseline). Calibrate
      // your own device for measurement work.
      c.depth = {365.456, 365.456, 254.878, 205.395, 512, 424, {}};
      c.color = {1081.37, 1081.37, 959.5, 539.5, 1920, 1080, {}};
      c.depth_to_color.translation_m = {-0.052, 0.0, 0.0};
      c.depth_unit_m = 0.001;
      break;
    case CameraPreset::kTumFr1:
    case CameraPreset::kTumFr2:
    case CameraPreset::kTumFr3: {
      // TUM RGB-D benchmark (Sturm et al. 2012), "File Formats" page: the depth images are already
      // registered to the colour camera, so both cameras share the colour intrinsics and the
      // extrinsics are the identity. 5000 depth units per metre.
      CameraIntrinsics k;
      if (preset == CameraPreset::kTumFr1) {
        k = {517.3, 516.5, 318.6, 255.3, 640, 480, {0.2624, -0.9531, -0.0054, 0.0026, 1.1633}};
      } else if (preset == CameraPreset::kTumFr2) {
        k = {520.9, 521.0, 325.1, 249.7, 640, 480, {0.2312, -0.7849, -0.0033, -0.0001, 0.9172}};
      } else {
        k = {535.4, 539.2, 320.1, 247.6, 640, 480, {}};
      }
      c.depth = k;
      c.color = k;
      c.depth_unit_m = 1.0 / 5000.0;
      break;
    }
  }
  return c;
}

std::optional<CameraPreset> PresetForDepthSize(cv::Size depth_size) {
  if (depth_size == cv::Size(512, 424)) return CameraPreset::kKinectV2;
  if (depth_size == cv::Size(640, 480)) return CameraPreset::kKinectV1;
  return std::nullopt;
}

RgbdCalibration GenericCalibration(cv::Size depth_size, cv::Size color_size, double depth_unit_m) {
  const auto make = [](cv::Size s) {
    const double f = 0.5 * s.width / std::tan(30.0 * CV_PI / 180.0);
    return CameraIntrinsics{f, f, 0.5 * (s.width - 1), 0.5 * (s.height - 1), s.width, s.height, {}};
  };
  RgbdCalibration c;
  c.name = "generic_60deg";
  c.depth = make(depth_size);
  c.color = make(color_size.area() > 0 ? color_size : depth_size);
  c.depth_unit_m = depth_unit_m;
  return c;
}

// ---- YAML ---------------------------------------------------------------------------------------

namespace {

void WriteIntrinsics(cv::FileStorage& fs, const char* key, const CameraIntrinsics& k) {
  fs << key << "{";
  fs << "width" << k.width << "height" << k.height;
  fs << "fx" << k.fx << "fy" << k.fy << "cx" << k.cx << "cy" << k.cy;
  fs << "distortion" << "[:";
  for (double d : k.distortion) fs << d;
  fs << "]";
  fs << "}";
}

double ReadNumber(const cv::FileNode& parent, const char* key, const std::string& where) {
  const cv::FileNode n = parent[key];
  if (n.empty() || n.isNone()) throw InvalidArgument(where + ": missing field '" + key + "'");
  if (!n.isReal() && !n.isInt()) throw InvalidArgument(where + ": field '" + key + "' must be a number");
  return static_cast<double>(n);
}

/// An image side: a whole number in 0..65536 (a cast of 1e10 or inf to int would be undefined).
int ReadSide(const cv::FileNode& parent, const char* key, const std::string& where) {
  const double v = ReadNumber(parent, key, where);
  if (!(v >= 0 && v <= 65536) || v != std::floor(v)) {
    throw InvalidArgument(where + ": field '" + key + "' must be a whole number of pixels in 0..65536 (got " +
                          std::to_string(v) + ")");
  }
  return static_cast<int>(v);
}

std::vector<double> ReadNumbers(const cv::FileNode& n, size_t expected, const std::string& where) {
  std::vector<double> v;
  if (n.isSeq()) {
    for (const auto& item : n) {
      if (!item.isReal() && !item.isInt()) throw InvalidArgument(where + " must hold numbers only");
      v.push_back(static_cast<double>(item));
    }
  } else if (n.isMap() && !n["data"].empty()) {  // !!opencv-matrix
    cv::Mat m;
    n >> m;
    m = m.reshape(1, 1);
    m.convertTo(m, CV_64F);
    v.assign(m.begin<double>(), m.end<double>());
  } else {
    throw InvalidArgument(where + " must be a list of " + std::to_string(expected) + " numbers");
  }
  if (v.size() != expected) {
    throw InvalidArgument(where + " must have " + std::to_string(expected) + " numbers (got " +
                          std::to_string(v.size()) + ")");
  }
  return v;
}

CameraIntrinsics ReadIntrinsics(const cv::FileNode& root, const char* key, const std::string& source) {
  const std::string where = source + ": " + key;
  const cv::FileNode n = root[key];
  if (n.empty() || !n.isMap()) throw InvalidArgument(source + ": missing section '" + key + "'");
  CameraIntrinsics k;
  k.width = ReadSide(n, "width", where);
  k.height = ReadSide(n, "height", where);
  k.fx = ReadNumber(n, "fx", where);
  k.fy = ReadNumber(n, "fy", where);
  k.cx = ReadNumber(n, "cx", where);
  k.cy = ReadNumber(n, "cy", where);
  const cv::FileNode d = n["distortion"];
  if (!d.empty() && !d.isNone()) {
    const std::vector<double> v = ReadNumbers(d, 5, where + ".distortion");
    for (int i = 0; i < 5; ++i) k.distortion[i] = v[i];
  }
  return k;
}

}  // namespace

std::string CalibrationToYaml(const RgbdCalibration& c) {
  cv::FileStorage fs(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  fs.writeComment(" rgbdhand calibration: depth camera, colour camera, depth-to-colour extrinsics\n"
                  " (P_color = R P_depth + T, metres) and the size of one depth unit in metres.");
  fs << "name" << c.name;
  fs << "depth_unit_m" << c.depth_unit_m;
  WriteIntrinsics(fs, "depth", c.depth);
  WriteIntrinsics(fs, "color", c.color);
  fs << "depth_to_color" << "{";
  fs << "rotation" << "[:";
  for (int i = 0; i < 9; ++i) fs << c.depth_to_color.rotation.val[i];
  fs << "]";
  fs << "translation_m" << "[:";
  for (int i = 0; i < 3; ++i) fs << c.depth_to_color.translation_m[i];
  fs << "]";
  fs << "}";
  return fs.releaseAndGetString();
}

RgbdCalibration CalibrationFromYaml(const std::string& yaml, const std::string& source) {
  // cv::FileStorage only recognises YAML text by its "%YAML" directive; accept files without it.
  const std::string text = yaml.rfind("%YAML", 0) == 0 ? yaml : "%YAML:1.0\n---\n" + yaml;
  cv::FileStorage fs;
  try {
    if (!fs.open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML)) {
      throw InvalidArgument(source + ": not a YAML calibration");
    }
  } catch (const cv::Exception& e) {
    throw InvalidArgument(source + ": not valid YAML (" + e.err + ")");
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw InvalidArgument(source + ": not valid YAML (" + e.what() + ")");
  }
  const cv::FileNode root = fs.root();
  if (root.empty() || !root.isMap()) throw InvalidArgument(source + ": not a YAML calibration (no map)");
  RgbdCalibration c;
  try {
    if (!root["name"].empty() && root["name"].isString()) c.name = static_cast<std::string>(root["name"]);
    c.depth_unit_m = ReadNumber(root, "depth_unit_m", source);
    c.depth = ReadIntrinsics(root, "depth", source);
    c.color = ReadIntrinsics(root, "color", source);
    const cv::FileNode e = root["depth_to_color"];
    if (!e.empty() && !e.isNone()) {
      if (!e.isMap()) throw InvalidArgument(source + ": depth_to_color must be a map");
      const std::vector<double> r = ReadNumbers(e["rotation"], 9, source + ": depth_to_color.rotation");
      const std::vector<double> t =
          ReadNumbers(e["translation_m"], 3, source + ": depth_to_color.translation_m");
      for (int i = 0; i < 9; ++i) c.depth_to_color.rotation.val[i] = r[i];
      for (int i = 0; i < 3; ++i) c.depth_to_color.translation_m[i] = t[i];
    }
  } catch (const cv::Exception& ex) {
    throw InvalidArgument(source + ": malformed calibration (" + ex.err + ")");
  } catch (const Error&) {
    throw;
  } catch (const std::exception& ex) {  // std::length_error and the like from the parser (fuzzing)
    throw InvalidArgument(source + ": malformed calibration (" + ex.what() + ")");
  }
  ThrowIfInvalid(c.Validate(), source);
  return c;
}

// ---- Geometry -----------------------------------------------------------------------------------

cv::Point3d BackProject(const CameraIntrinsics& k, double col, double row, double z_m) {
  return {z_m * (col - k.cx) / k.fx, z_m * (row - k.cy) / k.fy, z_m};
}

cv::Point2d Project(const CameraIntrinsics& k, const cv::Point3d& p) {
  if (!(p.z > 0)) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    return {nan, nan};
  }
  return {k.fx * p.x / p.z + k.cx, k.fy * p.y / p.z + k.cy};
}

cv::Point3d Transform(const Extrinsics& e, const cv::Point3d& p) {
  const cv::Vec3d q = e.rotation * cv::Vec3d(p.x, p.y, p.z) + e.translation_m;
  return {q[0], q[1], q[2]};
}

cv::Mat DepthTo3d(const cv::Mat& depth, double depth_unit_m, const CameraIntrinsics& k) {
  internal::RequireType(depth, CV_16UC1, "DepthTo3d", "depth");
  ThrowIfInvalid(k.Validate(), "DepthTo3d");
  if (!(depth_unit_m > 0)) throw InvalidArgument("DepthTo3d: depth_unit_m must be > 0");
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float unit = static_cast<float>(depth_unit_m);
  std::vector<float> x_per_col(depth.cols);
  for (int c = 0; c < depth.cols; ++c) x_per_col[c] = static_cast<float>((c - k.cx) / k.fx);
  cv::Mat out(depth.size(), CV_32FC3);
  for (int r = 0; r < depth.rows; ++r) {
    const uint16_t* d = depth.ptr<uint16_t>(r);
    cv::Vec3f* o = out.ptr<cv::Vec3f>(r);
    const float y_n = static_cast<float>((r - k.cy) / k.fy);
    for (int c = 0; c < depth.cols; ++c) {
      if (d[c] == 0) {
        o[c] = cv::Vec3f(nan, nan, nan);
      } else {
        const float z = d[c] * unit;
        o[c] = cv::Vec3f(z * x_per_col[c], z * y_n, z);
      }
    }
  }
  return out;
}

cv::Mat UndistortImage(const cv::Mat& image, const CameraIntrinsics& k) {
  if (image.empty()) throw InvalidArgument("UndistortImage: image must not be empty");
  ThrowIfInvalid(k.Validate(), "UndistortImage");
  internal::RequireSize(image, k.size(), "UndistortImage", "image", "the intrinsics' size");
  if (!k.HasDistortion()) return image;
  cv::Mat map1, map2;
  const cv::Mat K(k.K());
  const cv::Mat dist(1, 5, CV_64F, const_cast<double*>(k.distortion.data()));
  cv::initUndistortRectifyMap(K, dist, cv::noArray(), K, k.size(), CV_32FC1, map1, map2);
  const int interpolation = image.depth() == CV_16U && image.channels() == 1 ? cv::INTER_NEAREST
                                                                              : cv::INTER_LINEAR;
  cv::Mat out;
  cv::remap(image, out, map1, map2, interpolation, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  return out;
}

}  // namespace rgbdhand
