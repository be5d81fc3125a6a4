// Object fusion (issue 9, part 3; docs/reconstruct.md): masked depth frames of a moving object,
// aligned onto the model by point-to-plane ICP and integrated into Open3D's ScalableTSDFVolume in
// the object's frame. The only translation unit that sees Open3D's headers.

#include "rgbdhand/reconstruct.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <exception>
#include <fstream>
#include <sstream>
#include <utility>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <open3d/camera/PinholeCameraIntrinsic.h>
#include <open3d/geometry/Image.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/geometry/RGBDImage.h>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/pipelines/integration/ScalableTSDFVolume.h>
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/pipelines/registration/TransformationEstimation.h>
#include <opencv2/imgproc.hpp>

#include "internal/check.h"
#include "rgbdhand/error.h"
#include "rgbdhand/image_io.h"

namespace rgbdhand {

namespace fs = std::filesystem;
namespace o3d = open3d;

static_assert(std::endian::native == std::endian::little,
              "binary PLY writing assumes a little-endian machine");

std::vector<std::string> FusionParams::Validate() const {
  std::vector<std::string> problems;
  if (!(voxel_m >= 0.0005 && voxel_m <= 0.05)) problems.push_back("voxel_m must be in [0.0005, 0.05] m");
  if (!(sdf_trunc_m >= 2 * voxel_m && sdf_trunc_m <= 0.5)) {
    problems.push_back("sdf_trunc_m must be at least 2 voxel_m and at most 0.5 m");
  }
  if (!(max_depth_m > 0 && std::isfinite(max_depth_m))) problems.push_back("max_depth_m must be > 0");
  if (icp_iterations < 1 || icp_iterations > 1000) problems.push_back("icp_iterations must be in 1..1000");
  if (!(icp_max_distance_m > 0 && icp_max_distance_m <= 0.5)) {
    problems.push_back("icp_max_distance_m must be in (0, 0.5] m");
  }
  if (min_points < 10) problems.push_back("min_points must be >= 10");
  if (!(min_fitness >= 0 && min_fitness <= 1)) problems.push_back("min_fitness must be in [0, 1]");
  if (mask_erode_px < 0 || mask_erode_px > 20) problems.push_back("mask_erode_px must be in 0..20");
  return problems;
}

namespace {

cv::Matx44d ToCv(const Eigen::Matrix4d& m) {
  cv::Matx44d out;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) out(r, c) = m(r, c);
  return out;
}

Eigen::Matrix4d Translation(const Eigen::Vector3d& t) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.block<3, 1>(0, 3) = t;
  return m;
}

// Rigid inverse (exact for rotation + translation, unlike a general inverse).
Eigen::Matrix4d RigidInverse(const Eigen::Matrix4d& m) {
  Eigen::Matrix4d out = Eigen::Matrix4d::Identity();
  const Eigen::Matrix3d rt = m.block<3, 3>(0, 0).transpose();
  out.block<3, 3>(0, 0) = rt;
  out.block<3, 1>(0, 3) = -rt * m.block<3, 1>(0, 3);
  return out;
}

// Re-orthonormalises a rotation that products of ICP results may slowly bend.
Eigen::Matrix4d Orthonormalised(const Eigen::Matrix4d& m) {
  Eigen::Matrix4d out = m;
  const Eigen::Quaterniond q(Eigen::Matrix3d(m.block<3, 3>(0, 0)));
  out.block<3, 3>(0, 0) = q.normalized().toRotationMatrix();
  out.row(3) << 0, 0, 0, 1;
  return out;
}

std::string Fixed(double v, int decimals) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(decimals);
  s << v;
  return s.str();
}

// Open3D reports failures as std::runtime_error (utility::LogError); callers of rgbdhand expect
// rgbdhand::Error, so every Open3D call goes through here.
template <typename F>
auto CallOpen3D(const char* what, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(std::string("ObjectFusion: Open3D ") + what + " failed: " + e.what());
  }
}

cv::Vec3b ToBgr(const Eigen::Vector3d& rgb01) {
  auto ch = [](double v) { return static_cast<uchar>(std::clamp(std::lround(v * 255.0), 0L, 255L)); };
  return {ch(rgb01[2]), ch(rgb01[1]), ch(rgb01[0])};
}

}  // namespace

struct ObjectFusion::Impl {
  CameraIntrinsics k;
  FusionParams params;
  o3d::camera::PinholeCameraIntrinsic o3d_k;
  std::unique_ptr<o3d::pipelines::integration::ScalableTSDFVolume> volume;
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();       // object -> camera, last integrated frame
  Eigen::Matrix4d prev_pose = Eigen::Matrix4d::Identity();  // the integrated frame before it
  Eigen::Matrix4d first_pose = Eigen::Matrix4d::Identity();
  Eigen::Vector3d last_centroid_cam = Eigen::Vector3d::Zero();
  bool have_velocity = false;
  int integrated = 0;
  int skipped = 0;
};

ObjectFusion::ObjectFusion(const CameraIntrinsics& depth_intrinsics, FusionParams params)
    : impl_(std::make_unique<Impl>()) {
  ThrowIfInvalid(depth_intrinsics.Validate("depth_intrinsics"), "ObjectFusion");
  ThrowIfInvalid(params.Validate(), "ObjectFusion: params");
  impl_->k = depth_intrinsics;
  impl_->params = params;
  impl_->o3d_k = o3d::camera::PinholeCameraIntrinsic(depth_intrinsics.width, depth_intrinsics.height,
                                                     depth_intrinsics.fx, depth_intrinsics.fy,
                                                     depth_intrinsics.cx, depth_intrinsics.cy);
  impl_->volume = std::make_unique<o3d::pipelines::integration::ScalableTSDFVolume>(
      params.voxel_m, params.sdf_trunc_m, o3d::pipelines::integration::TSDFVolumeColorType::RGB8);
}

ObjectFusion::~ObjectFusion() = default;
ObjectFusion::ObjectFusion(ObjectFusion&&) noexcept = default;
ObjectFusion& ObjectFusion::operator=(ObjectFusion&&) noexcept = default;

int ObjectFusion::frames_integrated() const { return impl_->integrated; }
int ObjectFusion::frames_skipped() const { return impl_->skipped; }
cv::Matx44d ObjectFusion::object_to_camera() const { return ToCv(impl_->pose); }
const FusionParams& ObjectFusion::params() const { return impl_->params; }

FusionFrameReport ObjectFusion::Integrate(const cv::Mat& depth, double depth_unit_m,
                                          const cv::Mat& color_at_depth, const cv::Mat& mask) {
  Impl& m = *impl_;
  const FusionParams& p = m.params;
  const cv::Size size = m.k.size();
  internal::RequireType(depth, CV_16UC1, "ObjectFusion::Integrate", "depth");
  internal::RequireSize(depth, size, "ObjectFusion::Integrate", "depth", "the depth intrinsics");
  if (!(std::isfinite(depth_unit_m) && depth_unit_m > 0)) {
    throw InvalidArgument("ObjectFusion::Integrate: depth_unit_m must be finite and > 0 (got " +
                          std::to_string(depth_unit_m) + ")");
  }
  if (!color_at_depth.empty()) {
    internal::RequireType(color_at_depth, CV_8UC3, "ObjectFusion::Integrate", "color_at_depth");
    internal::RequireSize(color_at_depth, size, "ObjectFusion::Integrate", "color_at_depth", "the depth size");
  }
  internal::RequireType(mask, CV_8UC1, "ObjectFusion::Integrate", "mask");
  internal::RequireSize(mask, size, "ObjectFusion::Integrate", "mask", "the depth size");

  // The object's pixels: mask, eroded so that the outline's mixed readings stay out.
  cv::Mat object = mask != 0;
  if (p.mask_erode_px > 0) {
    cv::erode(object, object, cv::getStructuringElement(cv::MORPH_RECT, {3, 3}), {-1, -1}, p.mask_erode_px,
              cv::BORDER_CONSTANT, cv::Scalar(0));
  }

  // Metric depth and RGB colour images for Open3D (zero depth = not the object) and the frame's
  // cloud in camera coordinates for ICP.
  o3d::geometry::Image o3d_depth;
  o3d_depth.Prepare(size.width, size.height, 1, 4);
  o3d::geometry::Image o3d_color;
  o3d_color.Prepare(size.width, size.height, 3, 1);
  auto frame_cloud = std::make_shared<o3d::geometry::PointCloud>();
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  const double max_units = p.max_depth_m / depth_unit_m;
  for (int r = 0; r < size.height; ++r) {
    const uint16_t* d = depth.ptr<uint16_t>(r);
    const uchar* o = object.ptr<uchar>(r);
    const cv::Vec3b* col = color_at_depth.empty() ? nullptr : color_at_depth.ptr<cv::Vec3b>(r);
    float* zd = o3d_depth.PointerAt<float>(0, r);
    uint8_t* rgb = o3d_color.PointerAt<uint8_t>(0, r, 0);
    for (int c = 0; c < size.width; ++c) {
      const cv::Vec3b bgr = col ? col[c] : cv::Vec3b(128, 128, 128);
      rgb[3 * c + 0] = bgr[2];
      rgb[3 * c + 1] = bgr[1];
      rgb[3 * c + 2] = bgr[0];
      zd[c] = 0.f;
      if (!o[c] || d[c] == 0 || d[c] > max_units) continue;
      const double z = d[c] * depth_unit_m;
      zd[c] = static_cast<float>(z);
      const Eigen::Vector3d pt((c - m.k.cx) * z / m.k.fx, (r - m.k.cy) * z / m.k.fy, z);
      frame_cloud->points_.push_back(pt);
      centroid += pt;
    }
  }

  FusionFrameReport report;
  report.points = static_cast<int>(frame_cloud->points_.size());
  Eigen::Matrix4d predicted = m.integrated == 0 ? Eigen::Matrix4d::Identity() : m.pose;
  if (m.have_velocity && p.predict_motion && p.align) {
    predicted = Orthonormalised((m.pose * RigidInverse(m.prev_pose)) * m.pose);
  }
  report.object_to_camera = ToCv(predicted);
  if (report.points < p.min_points) {
    report.skipped_reason =
        "too few object points (" + std::to_string(report.points) + " < " + std::to_string(p.min_points) + ")";
    ++m.skipped;
    return report;
  }
  centroid /= static_cast<double>(report.points);

  Eigen::Matrix4d pose;
  if (m.integrated == 0) {
    pose = Translation(centroid);  // the object frame: this cloud's centroid, camera axes
    m.first_pose = pose;
    report.icp_fitness = 1;
  } else if (!p.align) {
    pose = m.first_pose;
    report.icp_fitness = 1;
  } else {
    // Initial guess: the predicted pose, shifted so that the last frame's centroid (carried along
    // with the object) lands on this frame's centroid.
    const Eigen::Vector3d last_centroid_obj =
        (RigidInverse(m.pose) * m.last_centroid_cam.homogeneous()).head<3>();
    const Eigen::Vector3d moved = (predicted * last_centroid_obj.homogeneous()).head<3>();
    const Eigen::Matrix4d init = Translation(centroid - moved) * predicted;

    const std::shared_ptr<o3d::geometry::PointCloud> model =
        CallOpen3D("model extraction", [&] { return m.volume->ExtractPointCloud(); });
    const std::shared_ptr<o3d::geometry::PointCloud> source =
        CallOpen3D("down-sampling", [&] { return frame_cloud->VoxelDownSample(p.voxel_m); });
    if (model->points_.size() < 3 || !model->HasNormals()) {
      report.skipped_reason = "the model has no surface yet";
      ++m.skipped;
      return report;
    }
    const o3d::pipelines::registration::RegistrationResult icp = CallOpen3D("ICP", [&] {
      return o3d::pipelines::registration::RegistrationICP(
          *source, *model, p.icp_max_distance_m, RigidInverse(init),
          o3d::pipelines::registration::TransformationEstimationPointToPlane(),
          o3d::pipelines::registration::ICPConvergenceCriteria(1e-6, 1e-6, p.icp_iterations));
    });
    report.icp_fitness = icp.fitness_;
    report.icp_rmse_m = icp.inlier_rmse_;
    pose = Orthonormalised(RigidInverse(icp.transformation_));
    report.object_to_camera = ToCv(pose);
    if (!(icp.fitness_ >= p.min_fitness)) {
      report.skipped_reason = "poor ICP fitness (" + Fixed(icp.fitness_, 2) + " < " + Fixed(p.min_fitness, 2) + ")";
      ++m.skipped;
      return report;
    }
  }

  // Open3D's extrinsic maps world (here: object) coordinates into the camera: object_to_camera.
  const o3d::geometry::RGBDImage rgbd(o3d_color, o3d_depth);
  CallOpen3D("TSDF integration", [&] { m.volume->Integrate(rgbd, m.o3d_k, pose); });
  m.have_velocity = m.integrated > 0;
  m.prev_pose = m.integrated > 0 ? m.pose : pose;
  m.pose = pose;
  m.last_centroid_cam = centroid;
  ++m.integrated;
  report.integrated = true;
  report.object_to_camera = ToCv(pose);
  return report;
}

FusedMesh ObjectFusion::ExtractMesh() const {
  FusedMesh out;
  if (impl_->integrated == 0) return out;
  const std::shared_ptr<o3d::geometry::TriangleMesh> mesh =
      CallOpen3D("mesh extraction", [&] { return impl_->volume->ExtractTriangleMesh(); });
  CallOpen3D("normals", [&] { mesh->ComputeVertexNormals(); });
  const int n = static_cast<int>(mesh->vertices_.size());
  const int t = static_cast<int>(mesh->triangles_.size());
  if (n == 0) return out;
  out.vertices_m.create(n, 1, CV_32FC3);
  out.normals.create(n, 1, CV_32FC3);
  out.colors_bgr.create(n, 1, CV_8UC3);
  const bool has_colors = mesh->HasVertexColors();
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d& v = mesh->vertices_[i];
    const Eigen::Vector3d& nn = mesh->vertex_normals_[i];
    out.vertices_m.at<cv::Vec3f>(i) = cv::Vec3f(float(v[0]), float(v[1]), float(v[2]));
    out.normals.at<cv::Vec3f>(i) = cv::Vec3f(float(nn[0]), float(nn[1]), float(nn[2]));
    out.colors_bgr.at<cv::Vec3b>(i) = has_colors ? ToBgr(mesh->vertex_colors_[i]) : cv::Vec3b(128, 128, 128);
  }
  out.triangles.create(t, 1, CV_32SC3);
  for (int i = 0; i < t; ++i) {
    const Eigen::Vector3i& tri = mesh->triangles_[i];
    out.triangles.at<cv::Vec3i>(i) = cv::Vec3i(tri[0], tri[1], tri[2]);
  }
  return out;
}

FusedCloud ObjectFusion::ExtractCloud() const {
  FusedCloud out;
  if (impl_->integrated == 0) return out;
  const std::shared_ptr<o3d::geometry::PointCloud> cloud =
      CallOpen3D("cloud extraction", [&] { return impl_->volume->ExtractPointCloud(); });
  const int n = static_cast<int>(cloud->points_.size());
  if (n == 0) return out;
  out.points_m.create(n, 1, CV_32FC3);
  out.normals.create(n, 1, CV_32FC3);
  out.colors_bgr.create(n, 1, CV_8UC3);
  const bool has_normals = cloud->HasNormals();
  const bool has_colors = cloud->HasColors();
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d& v = cloud->points_[i];
    out.points_m.at<cv::Vec3f>(i) = cv::Vec3f(float(v[0]), float(v[1]), float(v[2]));
    const Eigen::Vector3d nn = has_normals ? cloud->normals_[i] : Eigen::Vector3d::Zero();
    out.normals.at<cv::Vec3f>(i) = cv::Vec3f(float(nn[0]), float(nn[1]), float(nn[2]));
    out.colors_bgr.at<cv::Vec3b>(i) = has_colors ? ToBgr(cloud->colors_[i]) : cv::Vec3b(128, 128, 128);
  }
  return out;
}

ObjectFusion::MeshStats ComputeMeshStats(const FusedMesh& mesh) {
  ObjectFusion::MeshStats s;
  s.vertices = mesh.vertices_m.rows;
  s.triangles = mesh.triangles.rows;
  for (int i = 0; i < s.vertices; ++i) {
    const cv::Vec3f v = mesh.vertices_m.at<cv::Vec3f>(i);
    for (int a = 0; a < 3; ++a) {
      s.min_m[a] = i == 0 ? v[a] : std::min(s.min_m[a], double(v[a]));
      s.max_m[a] = i == 0 ? v[a] : std::max(s.max_m[a], double(v[a]));
    }
  }
  return s;
}

namespace {

// Binary little-endian PLY of coloured vertices with normals, and triangles when `triangles` is not
// empty; atomic (temporary file + rename).
void WritePlyFile(const fs::path& path, const char* what, const cv::Mat& vertices_m, const cv::Mat& normals,
                  const cv::Mat& colors_bgr, const cv::Mat& triangles) {
  const int n = vertices_m.rows;
  const int t = triangles.rows;
  WriteFileAtomically(path, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw IoError(std::string("cannot write ") + what + " " + path.string());
    out << "ply\nformat binary_little_endian 1.0\n"
        << "comment written by rgbdhand reconstruct; metres, object frame\n"
        << "element vertex " << n << "\n"
        << "property float x\nproperty float y\nproperty float z\n"
        << "property float nx\nproperty float ny\nproperty float nz\n"
        << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
    if (t > 0 || std::string(what) == "mesh") {
      out << "element face " << t << "\nproperty list uchar int vertex_indices\n";
    }
    out << "end_header\n";
    std::vector<char> buffer;
    buffer.reserve(size_t(n) * 27 + size_t(t) * 13);
    for (int i = 0; i < n; ++i) {
      char rec[27];
      std::memcpy(rec, &vertices_m.at<cv::Vec3f>(i)[0], 12);
      std::memcpy(rec + 12, &normals.at<cv::Vec3f>(i)[0], 12);
      const cv::Vec3b bgr = colors_bgr.at<cv::Vec3b>(i);
      rec[24] = char(bgr[2]);
      rec[25] = char(bgr[1]);
      rec[26] = char(bgr[0]);
      buffer.insert(buffer.end(), rec, rec + sizeof rec);
    }
    for (int i = 0; i < t; ++i) {
      char rec[13];
      rec[0] = 3;
      std::memcpy(rec + 1, &triangles.at<cv::Vec3i>(i)[0], 12);
      buffer.insert(buffer.end(), rec, rec + sizeof rec);
    }
    out.write(buffer.data(), std::streamsize(buffer.size()));
    out.close();
    if (!out) throw IoError(std::string("cannot write ") + what + " " + path.string() + " (disk full?)");
  });
}

}  // namespace

ObjectFusion::MeshStats ObjectFusion::WriteMeshPly(const fs::path& path) const {
  const FusedMesh mesh = ExtractMesh();
  const MeshStats stats = ComputeMeshStats(mesh);
  WritePlyFile(path, "mesh", mesh.vertices_m, mesh.normals, mesh.colors_bgr, mesh.triangles);
  return stats;
}

int ObjectFusion::WriteCloudPly(const fs::path& path) const {
  const FusedCloud cloud = ExtractCloud();
  WritePlyFile(path, "point cloud", cloud.points_m, cloud.normals, cloud.colors_bgr, cv::Mat());
  return cloud.points_m.rows;
}

}  // namespace rgbdhand
