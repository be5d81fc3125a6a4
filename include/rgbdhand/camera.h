#pragma once

/// \file camera.h
/// Pinhole camera model, RGB-D calibration, presets, back-projection and registration.
///
/// Conventions used throughout rgbdhand:
///  - Pixel indices are (row, col). A cv::Point is only built with x = col, y = row.
///  - Continuous pixel coordinates put the centre of pixel (row, col) at (x = col, y = row).
///  - Camera frames are right-handed: x to the right, y down, z forward along the optical axis.
///  - Depth images are CV_16UC1 in "depth units" (RgbdCalibration::depth_unit_m metres each);
///    0 means no reading. Metres appear only in geometry code and in names ending in _m.

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

namespace rgbdhand {

/// Pinhole intrinsics of one camera, with optional OpenCV-order distortion (k1, k2, p1, p2, k3).
/// The geometric functions in this header use the pinhole model only; images from a camera with
/// non-zero distortion should first go through UndistortImage().
struct CameraIntrinsics {
  double fx = 0;   ///< Focal length along x, pixels; > 0.
  double fy = 0;   ///< Focal length along y, pixels; > 0.
  double cx = 0;   ///< Principal point x (column), pixels.
  double cy = 0;   ///< Principal point y (row), pixels.
  int width = 0;   ///< Image width, pixels; > 0.
  int height = 0;  ///< Image height, pixels; > 0.
  std::array<double, 5> distortion{};  ///< k1, k2, p1, p2, k3; all zero = no distortion.

  bool HasDistortion() const;
  cv::Size size() const { return {width, height}; }
  cv::Matx33d K() const { return {fx, 0, cx, 0, fy, cy, 0, 0, 1}; }
  /// One message per invalid field; empty when usable. `name` prefixes each message.
  std::vector<std::string> Validate(const std::string& name = "intrinsics") const;
};

/// Rigid transform from the depth camera frame to the colour camera frame: P_color = R P_depth + T.
struct Extrinsics {
  cv::Matx33d rotation = cv::Matx33d::eye();  ///< R, orthonormal with det +1.
  cv::Vec3d translation_m{0, 0, 0};           ///< T, metres.

  std::vector<std::string> Validate() const;
  bool IsIdentity() const;
};

/// A colour frame with the camera that took it and where that camera sits relative to the depth
/// camera: what a stage needs to look up colour for depth pixels. Empty `image`: no colour.
struct ColorView {
  cv::Mat image;                 ///< CV_8UC3 BGR at `intrinsics`' size (RgbdFrame::color).
  CameraIntrinsics intrinsics;   ///< The colour camera (RgbdCalibration::color).
  Extrinsics depth_to_color;     ///< RgbdCalibration::depth_to_color.
};

/// Everything needed to turn a depth frame into metric 3D and relate it to a colour frame.
struct RgbdCalibration {
  std::string name;            ///< Free text: a preset name or where the calibration came from.
  CameraIntrinsics depth;      ///< Depth (IR) camera.
  CameraIntrinsics color;      ///< Colour camera.
  Extrinsics depth_to_color;   ///< Depth camera to colour camera.
  double depth_unit_m = 0.001; ///< Size of one depth unit, metres (0.001 = mm, 0.0002 = TUM's 1/5000).

  std::vector<std::string> Validate() const;
};

/// Built-in calibrations. Values and their sources are documented in docs/camera.md.
enum class CameraPreset {
  kKinectV1,  ///< Kinect for Xbox 360, 640x480 depth and colour (Burrus calibration).
  kKinectV2,  ///< Kinect for Xbox One, 512x424 depth, 1920x1080 colour (libfreenect2 factory defaults).
  kTumFr1,    ///< TUM RGB-D "freiburg1" Kinect, 640x480, depth unit 1/5000 m, colour registered.
  kTumFr2,    ///< TUM RGB-D "freiburg2".
  kTumFr3,    ///< TUM RGB-D "freiburg3".
};

std::string ToString(CameraPreset preset);
/// Accepts the ToString() names ("kinect_v1", "kinect_v2", "tum_fr1", "tum_fr2", "tum_fr3").
std::optional<CameraPreset> CameraPresetFromString(std::string_view name);
/// All preset names, for --help texts and error messages.
std::vector<std::string> CameraPresetNames();
RgbdCalibration PresetCalibration(CameraPreset preset);
/// The preset whose depth camera has this resolution: 512x424 -> Kinect v2, 640x480 -> Kinect v1.
std::optional<CameraPreset> PresetForDepthSize(cv::Size depth_size);
/// A calibration for sensors without a preset: 60 degree horizontal field of view, principal point
/// at the image centre, identity extrinsics. Good enough for viewing, not for measuring.
RgbdCalibration GenericCalibration(cv::Size depth_size, cv::Size color_size, double depth_unit_m);

/// YAML (cv::FileStorage) text of a calibration, and back. `source` names the text in errors.
/// \throws InvalidArgument when a field is missing, malformed or invalid (for example fx <= 0).
/// For text from elsewhere use ReadCalibration (calibration_io.h): it first checks the text with a
/// strict YAML parser, because OpenCV's own can hang on some malformed YAML (docs/reliability.md).
std::string CalibrationToYaml(const RgbdCalibration& calibration);
RgbdCalibration CalibrationFromYaml(const std::string& yaml, const std::string& source);

/// 3D point (metres, camera frame) of pixel (x = col, y = row) seen at depth z_m:
/// x = z (col - cx) / fx, y = z (row - cy) / fy, z = z.
cv::Point3d BackProject(const CameraIntrinsics& k, double col, double row, double z_m);
/// Pixel (x = col, y = row) of a 3D point in front of the camera (z > 0; NaN otherwise).
cv::Point2d Project(const CameraIntrinsics& k, const cv::Point3d& p_m);
/// Applies the extrinsics: R p + T.
cv::Point3d Transform(const Extrinsics& e, const cv::Point3d& p_m);

/// Whole-image back-projection.
/// \param depth CV_16UC1 depth in units of `depth_unit_m`; 0 = missing. Any size matching `k`
///              is expected, but only its own size is used (ROI views work).
/// \return CV_32FC3 points in metres, NaN in all three channels where depth is missing.
cv::Mat DepthTo3d(const cv::Mat& depth, double depth_unit_m, const CameraIntrinsics& k);

/// Depth mapped into the colour camera (P' = R P + T, then colour intrinsics) at colour
/// resolution. Each depth pixel is splatted over the colour pixels its footprint covers and a
/// z-buffer keeps the nearer surface. Holes are 0. Values are depths along the colour camera's z,
/// in the same depth units.
/// \param depth CV_16UC1 at calibration.depth's size.
cv::Mat RegisterDepthToColor(const cv::Mat& depth, const RgbdCalibration& calibration);

struct ColorAtDepthParams {
  bool bilinear = false;         ///< Bilinear colour sampling instead of nearest.
  bool check_occlusion = false;  ///< Reject colour samples hidden behind a nearer surface.
  int occlusion_grid_px = 4;     ///< Colour pixels per z-buffer cell side for the occlusion check; 1, 2, 4 .. 64.
  double occlusion_tolerance_m = 0.03;  ///< A sample is occluded when this much behind the z-buffer.

  std::vector<std::string> Validate() const;
};

/// Colour sampled at depth resolution: for each valid depth pixel, the colour of the colour-camera
/// pixel its 3D point projects to. The cheap direction of registration, the one the pipeline uses.
/// \param depth CV_16UC1 at calibration.depth's size. \param color CV_8UC3 BGR at calibration.color's size.
/// \return CV_8UC3 at depth size; black where depth is missing, the point falls outside the colour
///         image, or (with check_occlusion) the point is hidden in the colour view.
cv::Mat ColorAtDepth(const cv::Mat& depth, const cv::Mat& color, const RgbdCalibration& calibration,
                     const ColorAtDepthParams& params = {});

/// Removes lens distortion: remaps `image` to the pinhole model of `k` with zero distortion.
/// Depth (CV_16UC1) is remapped with nearest neighbour so no depth is invented across edges;
/// other types bilinearly. Returns the input unchanged when `k` has no distortion.
cv::Mat UndistortImage(const cv::Mat& image, const CameraIntrinsics& k);

}  // namespace rgbdhand
