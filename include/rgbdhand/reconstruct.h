#pragma once

/// \file reconstruct.h  (target rgbdhand::reconstruct; optional, built only with Open3D)
/// A held object fused over a sequence into one 3D model (issue 9; docs/reconstruct.md).
///
/// The object moves (it is in a hand) and the camera does not, so the model lives in the object's
/// own frame: the first integrated frame fixes it (origin at that frame's object-cloud centroid,
/// axes parallel to the depth camera's). Each later frame's masked cloud is aligned onto the model
/// with point-to-plane ICP, then integrated into a truncated signed distance volume (Open3D's
/// ScalableTSDFVolume) seen from the estimated pose. The surface comes out as a coloured triangle
/// mesh (marching cubes) or point cloud, in metres, object frame.
///
///   ObjectFusion fusion(frame.calibration.depth);
///   for (...) {
///     FusionFrameReport r = fusion.Integrate(f.depth, f.depth_unit_m, color_at_depth, object_mask);
///   }
///   fusion.WriteMeshPly("object.ply");
///
/// No Open3D type appears here: the target links Open3D privately (PIMPL). Code that must also
/// build without Open3D tests `#if defined(RGBDHAND_HAVE_OPEN3D)`, which the CLI and the tests get
/// from the build when this target exists.

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "rgbdhand/camera.h"

namespace rgbdhand {

struct FusionParams {
  double voxel_m = 0.003;      ///< TSDF voxel edge, metres; [0.0005, 0.05]. Also the ICP sampling.
  double sdf_trunc_m = 0.012;  ///< TSDF truncation distance, metres; >= 2 voxel_m, <= 0.5.
  double max_depth_m = 4.0;    ///< Readings farther than this are ignored, metres; > 0.
  /// ICP each frame's object cloud onto the model. Off: the object is assumed still (every frame
  /// is integrated at the first frame's pose), which suits a static object in front of a still camera.
  bool align = true;
  int icp_iterations = 30;           ///< Point-to-plane ICP iterations per frame; 1..1000.
  double icp_max_distance_m = 0.02;  ///< ICP correspondence distance, metres; > 0, <= 0.5.
  int min_points = 200;              ///< Frames with fewer object points (after erosion) are skipped; >= 10.
  /// Frames whose ICP fitness (share of the frame's points with a model point within
  /// icp_max_distance_m after alignment) is below this are skipped; 0..1.
  double min_fitness = 0.3;
  /// The mask is eroded by this many pixels first: depth sensors mix object and background at the
  /// object's outline (flying pixels), which would otherwise smear the model; 0..20.
  int mask_erode_px = 1;
  /// Predict each frame's pose from the previous frame's motion (constant velocity) before ICP,
  /// instead of starting from the previous pose; helps with steady turns.
  bool predict_motion = true;

  std::vector<std::string> Validate() const;
};

/// What happened to one frame.
struct FusionFrameReport {
  bool integrated = false;
  std::string skipped_reason;  ///< Empty when integrated; else why ("too few object points (57 < 200)", ...).
  int points = 0;              ///< Object points of the frame that went into ICP and integration.
  double icp_fitness = 0;      ///< 0..1; 1 for the first frame and without alignment.
  double icp_rmse_m = 0;       ///< RMS point-to-point distance of the ICP inliers, metres.
  /// The estimated pose: P_camera = object_to_camera * P_object (homogeneous, metres). For a frame
  /// skipped before ICP, the pose it was predicted at.
  cv::Matx44d object_to_camera = cv::Matx44d::eye();
};

/// A coloured triangle mesh, object frame.
struct FusedMesh {
  cv::Mat vertices_m;  ///< CV_32FC3, N x 1, metres.
  cv::Mat normals;     ///< CV_32FC3, N x 1, unit.
  cv::Mat colors_bgr;  ///< CV_8UC3, N x 1.
  cv::Mat triangles;   ///< CV_32SC3, M x 1: vertex indices, counter-clockwise seen from outside.
};

/// A coloured point cloud, object frame.
struct FusedCloud {
  cv::Mat points_m;    ///< CV_32FC3, N x 1, metres.
  cv::Mat normals;     ///< CV_32FC3, N x 1, unit.
  cv::Mat colors_bgr;  ///< CV_8UC3, N x 1.
};

class ObjectFusion {
 public:
  /// \param depth_intrinsics The depth camera (pinhole; undistort depth with non-zero distortion
  ///        first, see UndistortImage). \throws InvalidArgument on invalid intrinsics or params.
  explicit ObjectFusion(const CameraIntrinsics& depth_intrinsics, FusionParams params = {});
  ~ObjectFusion();
  ObjectFusion(ObjectFusion&&) noexcept;
  ObjectFusion& operator=(ObjectFusion&&) noexcept;
  ObjectFusion(const ObjectFusion&) = delete;
  ObjectFusion& operator=(const ObjectFusion&) = delete;

  /// Aligns one frame's object onto the model and integrates it (or skips it, saying why).
  /// \param depth CV_16UC1 at the intrinsics' size, in units of depth_unit_m; 0 = no reading.
  /// \param depth_unit_m Metres per depth unit; finite, > 0.
  /// \param color_at_depth CV_8UC3 BGR at the depth size (ColorAtDepth), or empty: grey.
  /// \param mask CV_8UC1 at the depth size, non-zero = the object.
  /// Inputs are not modified; ROI views work.
  /// \throws InvalidArgument on wrong types or sizes or a bad depth unit.
  FusionFrameReport Integrate(const cv::Mat& depth, double depth_unit_m, const cv::Mat& color_at_depth,
                              const cv::Mat& mask);

  int frames_integrated() const;
  int frames_skipped() const;
  /// The pose of the last integrated frame (identity before the first).
  cv::Matx44d object_to_camera() const;
  const FusionParams& params() const;

  /// The model's surface (marching cubes); empty before the first integrated frame.
  FusedMesh ExtractMesh() const;
  /// The model's surface as points (one per zero crossing along a voxel edge) with normals.
  FusedCloud ExtractCloud() const;

  struct MeshStats {
    int vertices = 0;
    int triangles = 0;
    cv::Vec3d min_m{0, 0, 0};  ///< Axis-aligned bounds of the vertices, object frame (0 when empty).
    cv::Vec3d max_m{0, 0, 0};
  };
  /// Coloured triangle mesh as binary little-endian PLY (x y z nx ny nz float, red green blue
  /// uchar; faces as uchar-counted int lists), written atomically (temporary file + rename).
  /// \throws IoError when the file cannot be written (nothing is left behind then).
  MeshStats WriteMeshPly(const std::filesystem::path& path) const;
  /// Coloured point cloud (ExtractCloud) as binary PLY, the mesh's vertex layout without faces,
  /// atomically; returns the number of points. \throws IoError as WriteMeshPly.
  int WriteCloudPly(const std::filesystem::path& path) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Bounds of a mesh's vertices (MeshStats without the file).
ObjectFusion::MeshStats ComputeMeshStats(const FusedMesh& mesh);

}  // namespace rgbdhand
