// Object fusion (reconstruct.h; issue 9, part 3). A box turning about its own vertical axis in front
// of a still camera, rendered with the synthetic renderer, fused into one model: the model's size
// in the box's own frame, the estimated poses against the true ones, the PLY files, bad input, and
// the reconstruct command.

#include "rgbdhand/reconstruct.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "rgbdhand/camera.h"
#include "rgbdhand/error.h"
#include "rgbdhand/image_io.h"
#include "rgbdhand/recording.h"
#include "rgbdhand/synth_geometry.h"
#include "rgbdhand/synth_render.h"
#include "support/cli_runner.h"
#include "support/error_of.h"
#include "support/temp_dir.h"

namespace rgbdhand {
namespace {

namespace fs = std::filesystem;

// ---- The scene: a 12 x 8 x 6 cm box, tilted 35 degrees towards the camera so its top shows, turning
// about its own vertical (local y) axis by kStepDeg per frame, 0.8 m away, a wall behind it. -----

constexpr double kPi = 3.14159265358979323846;
const cv::Vec3d kHalfExtents{0.06, 0.04, 0.03};
const cv::Vec3d kBoxCenter{0.02, 0.01, 0.80};
constexpr double kTiltDeg = 35;
constexpr double kStartDeg = 25;
constexpr double kStepDeg = 6;
constexpr double kUnit = 0.001;

CameraIntrinsics Camera() { return PresetCalibration(CameraPreset::kKinectV2).depth; }

cv::Matx33d BoxRotation(int frame) {
  return AxisAngle({1, 0, 0}, -kTiltDeg * kPi / 180) * AxisAngle({0, 1, 0}, (kStartDeg + kStepDeg * frame) * kPi / 180);
}

struct RenderedFrame {
  cv::Mat depth;  // CV_16UC1, mm
  cv::Mat color;  // CV_8UC3 at depth size
  cv::Mat mask;   // CV_8UC1, 255 = box
};

RenderedFrame RenderBox(int frame, const DepthNoiseParams& noise) {
  Scene scene;
  scene.primitives.push_back(Primitive::Box(kBoxCenter, BoxRotation(frame), kHalfExtents).WithAlbedo({0.2f, 0.5f, 0.8f}));
  scene.primitives.push_back(Primitive::Plane({0, 0, 1.6}, {0, 0, -1}).WithAlbedo({0.6f, 0.6f, 0.6f}));
  const CameraIntrinsics k = Camera();
  const RenderedView view = RasterizeScene(scene, k);
  RenderedFrame f;
  f.depth = MakeDepthImage(scene, view, k, kUnit, noise, 1000 + static_cast<uint64_t>(frame));
  f.color = ShadeColor(scene, view, k);
  f.mask = view.primitive == 0;
  return f;
}

// The true object_to_camera of a frame in the fusion's object frame (origin at frame 0's cloud
// centroid `origin_cam`, camera axes): P_cam = R_k R_0^T (P_obj + origin - c) + c.
cv::Matx44d TruePose(int frame, const cv::Vec3d& origin_cam) {
  const cv::Matx33d r = BoxRotation(frame) * BoxRotation(0).t();
  const cv::Vec3d t = r * (origin_cam - kBoxCenter) + kBoxCenter;
  return {r(0, 0), r(0, 1), r(0, 2), t[0], r(1, 0), r(1, 1), r(1, 2), t[1],
          r(2, 0), r(2, 1), r(2, 2), t[2], 0,       0,       0,       1};
}

double RotationErrorDeg(const cv::Matx44d& a, const cv::Matx44d& b) {
  const cv::Matx33d ra = a.get_minor<3, 3>(0, 0), rb = b.get_minor<3, 3>(0, 0);
  const cv::Matx33d d = ra.t() * rb;
  const double c = std::clamp((cv::trace(d) - 1) / 2, -1.0, 1.0);
  return std::acos(c) * 180 / kPi;
}

double TranslationError(const cv::Matx44d& a, const cv::Matx44d& b) {
  return cv::norm(cv::Vec3d(a(0, 3) - b(0, 3), a(1, 3) - b(1, 3), a(2, 3) - b(2, 3)));
}

// The model's vertices in the box's own frame at frame 0: P_box = R_0^T (P_obj + origin - c).
cv::Vec3d ExtentInBoxFrame(const FusedMesh& mesh, const cv::Vec3d& origin_cam, double lo_q, double hi_q) {
  std::vector<double> coord[3];
  const cv::Matx33d rt = BoxRotation(0).t();
  for (int i = 0; i < mesh.vertices_m.rows; ++i) {
    const cv::Vec3f v = mesh.vertices_m.at<cv::Vec3f>(i);
    const cv::Vec3d b = rt * (cv::Vec3d(v[0], v[1], v[2]) + origin_cam - kBoxCenter);
    for (int a = 0; a < 3; ++a) coord[a].push_back(b[a]);
  }
  cv::Vec3d extent;
  for (int a = 0; a < 3; ++a) {
    std::sort(coord[a].begin(), coord[a].end());
    const auto at = [&](double q) { return coord[a][static_cast<size_t>(q * (coord[a].size() - 1))]; };
    extent[a] = at(hi_q) - at(lo_q);
  }
  return extent;
}

cv::Vec3d FirstCentroid(const RenderedFrame& f, int erode_px) {
  cv::Mat object = f.mask.clone();
  if (erode_px > 0) cv::erode(object, object, cv::getStructuringElement(cv::MORPH_RECT, {3, 3}), {-1, -1}, erode_px);
  const CameraIntrinsics k = Camera();
  cv::Vec3d sum(0, 0, 0);
  int n = 0;
  for (int r = 0; r < f.depth.rows; ++r)
    for (int c = 0; c < f.depth.cols; ++c) {
      const uint16_t d = f.depth.at<uint16_t>(r, c);
      if (!object.at<uchar>(r, c) || d == 0) continue;
      const cv::Point3d p = BackProject(k, c, r, d * kUnit);
      sum += cv::Vec3d(p.x, p.y, p.z);
      ++n;
    }
  return n ? sum / n : sum;
}

struct FusionRun {
  std::vector<FusionFrameReport> reports;
  double max_rotation_error_deg = 0;
  double max_translation_error_m = 0;
  cv::Vec3d extent_m;
  cv::Vec3d origin_cam;
  FusedMesh mesh;
  double integrate_ms = 0;  // all Integrate calls
};

FusionRun Fuse(int frames, const DepthNoiseParams& noise, FusionParams params = {}) {
  ObjectFusion fusion(Camera(), params);
  FusionRun run;
  for (int i = 0; i < frames; ++i) {
    const RenderedFrame f = RenderBox(i, noise);
    if (i == 0) run.origin_cam = FirstCentroid(f, params.mask_erode_px);
    const auto t0 = std::chrono::steady_clock::now();
    run.reports.push_back(fusion.Integrate(f.depth, kUnit, f.color, f.mask));
    run.integrate_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const FusionFrameReport& r = run.reports.back();
    if (r.integrated) {
      run.max_rotation_error_deg = std::max(run.max_rotation_error_deg, RotationErrorDeg(r.object_to_camera, TruePose(i, run.origin_cam)));
      run.max_translation_error_m = std::max(run.max_translation_error_m, TranslationError(r.object_to_camera, TruePose(i, run.origin_cam)));
    }
  }
  run.mesh = fusion.ExtractMesh();
  run.extent_m = ExtentInBoxFrame(run.mesh, run.origin_cam, 0.0, 1.0);
  return run;
}

int Integrated(const FusionRun& run) {
  return static_cast<int>(std::count_if(run.reports.begin(), run.reports.end(), [](const FusionFrameReport& r) { return r.integrated; }));
}

void PrintRun(const char* name, const FusionRun& run) {
  std::printf("%s: %d/%zu frames integrated, extent in the box frame %.4f x %.4f x %.4f m (true 0.12 x 0.08 x 0.06), "
              "max pose error %.2f deg %.4f m, %d vertices, %.1f ms per Integrate\n",
              name, Integrated(run), run.reports.size(), run.extent_m[0], run.extent_m[1], run.extent_m[2],
              run.max_rotation_error_deg, run.max_translation_error_m, run.mesh.vertices_m.rows,
              run.integrate_ms / std::max<size_t>(1, run.reports.size()));
}

constexpr int kFrames = 25;  // 25 frames of 6 degrees: 144 degrees of turn, every side face seen

TEST(Reconstruct, BoxWithoutNoiseMatchesItsSizeAndPoses) {
  const FusionRun run = Fuse(kFrames, NoDepthNoise());
  PrintRun("no noise", run);
  EXPECT_EQ(Integrated(run), kFrames);
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(run.extent_m[a], 2 * kHalfExtents[a], 0.01) << "axis " << a;
  EXPECT_LT(run.max_rotation_error_deg, 4.0);
  EXPECT_LT(run.max_translation_error_m, 0.01);
  EXPECT_GT(run.mesh.triangles.rows, 1000);
}

TEST(Reconstruct, BoxWithKinect2NoiseMatchesItsSizeAndPoses) {
  const FusionRun run = Fuse(kFrames, Kinect2Noise());
  PrintRun("Kinect v2 noise", run);
  EXPECT_GE(Integrated(run), kFrames - 2);
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(run.extent_m[a], 2 * kHalfExtents[a], 0.015) << "axis " << a;
  EXPECT_LT(run.max_rotation_error_deg, 6.0);
  EXPECT_LT(run.max_translation_error_m, 0.015);
}

TEST(Reconstruct, WithoutAlignmentATurningObjectSmears) {
  // The control for the test above: integrated at the first pose, the turning box's model grows well
  // beyond the box, which is what ICP prevents.
  FusionParams p;
  p.align = false;
  const FusionRun run = Fuse(12, NoDepthNoise(), p);
  EXPECT_EQ(Integrated(run), 12);
  EXPECT_GT(run.max_rotation_error_deg, 30.0);
  EXPECT_GT(std::max({run.extent_m[0] - 0.12, run.extent_m[1] - 0.08, run.extent_m[2] - 0.06}), 0.015);
}

TEST(Reconstruct, MeshNormalsPointOutOfTheBox) {
  const FusionRun run = Fuse(6, NoDepthNoise());
  cv::Vec3d center(0, 0, 0);
  for (int i = 0; i < run.mesh.vertices_m.rows; ++i) center += cv::Vec3d(run.mesh.vertices_m.at<cv::Vec3f>(i));
  center /= run.mesh.vertices_m.rows;
  // The visible faces' centre lies inside the box's convex hull seen from the camera side, so the
  // vertex normals of a closed-from-the-front surface point away from it on average.
  int outward = 0;
  for (int i = 0; i < run.mesh.vertices_m.rows; ++i) {
    const cv::Vec3d v(run.mesh.vertices_m.at<cv::Vec3f>(i));
    const cv::Vec3d n(run.mesh.normals.at<cv::Vec3f>(i));
    const cv::Vec3d to_camera = -(v + run.origin_cam);  // the camera is at the object-frame point -origin
    outward += n.dot(to_camera) > 0 ? 1 : 0;
  }
  EXPECT_GT(outward, 0.9 * run.mesh.vertices_m.rows);
}

// ---- PLY files ---------------------------------------------------------------------------------

struct PlyFile {
  std::string header;
  int vertices = -1;
  int faces = -1;
  bool has_faces = false;
  std::string body;
};

PlyFile ReadPly(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  PlyFile f;
  const size_t end = bytes.find("end_header\n");
  if (end == std::string::npos) return f;
  f.header = bytes.substr(0, end + 11);
  f.body = bytes.substr(end + 11);
  std::istringstream lines(f.header);
  std::string line;
  while (std::getline(lines, line)) {
    if (line.rfind("element vertex ", 0) == 0) f.vertices = std::stoi(line.substr(15));
    if (line.rfind("element face ", 0) == 0) {
      f.faces = std::stoi(line.substr(13));
      f.has_faces = true;
    }
  }
  return f;
}

TEST(Reconstruct, PlyFilesReadBack) {
  test::TempDir dir("reconstruct");
  ObjectFusion fusion(Camera());
  for (int i = 0; i < 4; ++i) {
    const RenderedFrame f = RenderBox(i, NoDepthNoise());
    ASSERT_TRUE(fusion.Integrate(f.depth, kUnit, f.color, f.mask).integrated);
  }
  const ObjectFusion::MeshStats s = fusion.WriteMeshPly(dir / "mesh.ply");
  const PlyFile mesh = ReadPly(dir / "mesh.ply");
  ASSERT_EQ(mesh.vertices, s.vertices);
  ASSERT_EQ(mesh.faces, s.triangles);
  EXPECT_GT(s.vertices, 500);
  EXPECT_NE(mesh.header.find("format binary_little_endian 1.0"), std::string::npos);
  ASSERT_EQ(mesh.body.size(), size_t(s.vertices) * 27 + size_t(s.triangles) * 13);
  // Every vertex inside the stats' bounds, every face a triangle of existing vertices.
  for (int i = 0; i < s.vertices; ++i) {
    float xyz[3];
    std::memcpy(xyz, mesh.body.data() + size_t(i) * 27, 12);
    for (int a = 0; a < 3; ++a) {
      ASSERT_GE(xyz[a], s.min_m[a] - 1e-6);
      ASSERT_LE(xyz[a], s.max_m[a] + 1e-6);
    }
  }
  for (int i = 0; i < s.triangles; ++i) {
    const char* rec = mesh.body.data() + size_t(s.vertices) * 27 + size_t(i) * 13;
    ASSERT_EQ(rec[0], 3);
    int32_t idx[3];
    std::memcpy(idx, rec + 1, 12);
    for (const int32_t v : idx) ASSERT_TRUE(v >= 0 && v < s.vertices);
  }
  // Along each axis, a model of a 12 x 8 x 6 cm box spans at most the box's diagonal.
  for (int a = 0; a < 3; ++a) EXPECT_LT(s.max_m[a] - s.min_m[a], cv::norm(2 * kHalfExtents) + 0.01);

  const int points = fusion.WriteCloudPly(dir / "cloud.ply");
  const PlyFile cloud = ReadPly(dir / "cloud.ply");
  EXPECT_GT(points, 500);
  EXPECT_EQ(cloud.vertices, points);
  EXPECT_FALSE(cloud.has_faces);
  EXPECT_EQ(cloud.body.size(), size_t(points) * 27);
  // Nothing but the two files (no temporary left behind).
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) files += e.is_regular_file() ? 1 : 0;
  EXPECT_EQ(files, 2);
}

TEST(Reconstruct, EmptyModelWritesAnEmptyMesh) {
  test::TempDir dir("reconstruct");
  const ObjectFusion fusion(Camera());
  const ObjectFusion::MeshStats s = fusion.WriteMeshPly(dir / "empty.ply");
  EXPECT_EQ(s.vertices, 0);
  EXPECT_EQ(ReadPly(dir / "empty.ply").vertices, 0);
  EXPECT_EQ(fusion.WriteCloudPly(dir / "empty_cloud.ply"), 0);
}

TEST(Reconstruct, WriteErrorsAreIoErrorsAndLeaveNothing) {
  test::TempDir dir("reconstruct");
  ObjectFusion fusion(Camera());
  const RenderedFrame f = RenderBox(0, NoDepthNoise());
  fusion.Integrate(f.depth, kUnit, f.color, f.mask);
  EXPECT_THROW(fusion.WriteMeshPly(dir / "no_such_folder" / "mesh.ply"), IoError);
  EXPECT_THROW(fusion.WriteCloudPly(dir / "no_such_folder" / "cloud.ply"), IoError);
  std::filesystem::create_directory(dir / "a_folder");
  EXPECT_THROW(fusion.WriteMeshPly(dir / "a_folder"), IoError);
  int entries = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir.path())) ++entries;
  EXPECT_EQ(entries, 1);  // a_folder only
}

// ---- Frames that are skipped, input contracts ------------------------------------------------

TEST(Reconstruct, SkipsFramesWithTooFewPoints) {
  ObjectFusion fusion(Camera());
  const RenderedFrame f = RenderBox(0, NoDepthNoise());
  const cv::Mat nothing = cv::Mat::zeros(f.mask.size(), CV_8UC1);
  const FusionFrameReport r = fusion.Integrate(f.depth, kUnit, f.color, nothing);
  EXPECT_FALSE(r.integrated);
  EXPECT_NE(r.skipped_reason.find("too few object points (0 < 200)"), std::string::npos) << r.skipped_reason;
  EXPECT_EQ(fusion.frames_integrated(), 0);
  EXPECT_EQ(fusion.frames_skipped(), 1);
  EXPECT_TRUE(fusion.ExtractMesh().vertices_m.empty());
  // Depth beyond max_depth_m does not count either.
  ObjectFusion near_only(Camera(), {.max_depth_m = 0.5});
  EXPECT_FALSE(near_only.Integrate(f.depth, kUnit, f.color, f.mask).integrated);
  // Then a good frame is the first one.
  EXPECT_TRUE(fusion.Integrate(f.depth, kUnit, f.color, f.mask).integrated);
  EXPECT_EQ(fusion.frames_integrated(), 1);
}

TEST(Reconstruct, SkipsAFrameThatDoesNotFitTheModel) {
  ObjectFusion fusion(Camera(), {.min_fitness = 0.9});
  const RenderedFrame f = RenderBox(0, NoDepthNoise());
  ASSERT_TRUE(fusion.Integrate(f.depth, kUnit, f.color, f.mask).integrated);
  // A patch of the wall instead of the box: no surface of the model like it.
  cv::Mat wall = cv::Mat::zeros(f.mask.size(), CV_8UC1);
  wall(cv::Rect(20, 20, 60, 60)).setTo(255);
  const FusionFrameReport r = fusion.Integrate(f.depth, kUnit, f.color, wall);
  EXPECT_FALSE(r.integrated);
  EXPECT_NE(r.skipped_reason.find("poor ICP fitness"), std::string::npos) << r.skipped_reason;
  EXPECT_LT(r.icp_fitness, 0.9);
  EXPECT_EQ(fusion.frames_integrated(), 1);
}

TEST(Reconstruct, RoiViewsAndInputsUnchanged) {
  const RenderedFrame f = RenderBox(0, NoDepthNoise());
  // The same frame inside a larger image, passed as ROI views.
  const cv::Rect roi(7, 5, f.depth.cols, f.depth.rows);
  cv::Mat big_depth = cv::Mat::zeros(f.depth.rows + 12, f.depth.cols + 14, CV_16UC1);
  cv::Mat big_color = cv::Mat::zeros(big_depth.size(), CV_8UC3);
  cv::Mat big_mask = cv::Mat::zeros(big_depth.size(), CV_8UC1);
  f.depth.copyTo(big_depth(roi));
  f.color.copyTo(big_color(roi));
  f.mask.copyTo(big_mask(roi));
  const cv::Mat depth_before = big_depth.clone(), mask_before = big_mask.clone();
  ObjectFusion a(Camera()), b(Camera());
  const FusionFrameReport ra = a.Integrate(f.depth, kUnit, f.color, f.mask);
  const FusionFrameReport rb = b.Integrate(big_depth(roi), kUnit, big_color(roi), big_mask(roi));
  EXPECT_EQ(ra.points, rb.points);
  EXPECT_EQ(a.ExtractMesh().vertices_m.rows, b.ExtractMesh().vertices_m.rows);
  EXPECT_EQ(cv::norm(big_depth, depth_before, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(big_mask, mask_before, cv::NORM_INF), 0);
  // Without colour the model is grey.
  ObjectFusion grey(Camera());
  ASSERT_TRUE(grey.Integrate(f.depth, kUnit, cv::Mat(), f.mask).integrated);
  const FusedMesh m = grey.ExtractMesh();
  ASSERT_GT(m.colors_bgr.rows, 0);
  EXPECT_EQ(m.colors_bgr.at<cv::Vec3b>(0), cv::Vec3b(128, 128, 128));
}

TEST(Reconstruct, BadInputThrowsInvalidArgument) {
  const RenderedFrame f = RenderBox(0, NoDepthNoise());
  ObjectFusion fusion(Camera());
  const cv::Mat small(10, 10, CV_16UC1, cv::Scalar(800));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  using test::ErrorOf;
  EXPECT_NE(ErrorOf<InvalidArgument>([&] { fusion.Integrate(cv::Mat(), kUnit, f.color, f.mask); }).find("depth"), std::string::npos);
  cv::Mat depth_f;
  f.depth.convertTo(depth_f, CV_32F);
  EXPECT_NE(ErrorOf<InvalidArgument>([&] { fusion.Integrate(depth_f, kUnit, f.color, f.mask); }).find("CV_16UC1"), std::string::npos);
  EXPECT_THROW(fusion.Integrate(small, kUnit, f.color, f.mask), InvalidArgument);
  EXPECT_NE(ErrorOf<InvalidArgument>([&] { fusion.Integrate(f.depth, 0.0, f.color, f.mask); }).find("depth_unit_m"), std::string::npos);
  EXPECT_THROW(fusion.Integrate(f.depth, -0.001, f.color, f.mask), InvalidArgument);
  EXPECT_THROW(fusion.Integrate(f.depth, nan, f.color, f.mask), InvalidArgument);
  EXPECT_THROW(fusion.Integrate(f.depth, kUnit, cv::Mat(f.depth.size(), CV_8UC1, cv::Scalar(0)), f.mask), InvalidArgument);
  EXPECT_THROW(fusion.Integrate(f.depth, kUnit, cv::Mat(10, 10, CV_8UC3), f.mask), InvalidArgument);
  EXPECT_NE(ErrorOf<InvalidArgument>([&] { fusion.Integrate(f.depth, kUnit, f.color, cv::Mat()); }).find("mask"), std::string::npos);
  EXPECT_THROW(fusion.Integrate(f.depth, kUnit, f.color, cv::Mat(f.depth.size(), CV_16UC1, cv::Scalar(1))), InvalidArgument);
  EXPECT_THROW(fusion.Integrate(f.depth, kUnit, f.color, cv::Mat(10, 10, CV_8UC1)), InvalidArgument);
  EXPECT_EQ(fusion.frames_integrated() + fusion.frames_skipped(), 0);  // nothing counted

  EXPECT_NE(ErrorOf<InvalidArgument>([&] { ObjectFusion(Camera(), {.voxel_m = 0}); }).find("voxel_m"), std::string::npos);
  EXPECT_THROW(ObjectFusion(Camera(), {.voxel_m = nan}), InvalidArgument);
  EXPECT_THROW(ObjectFusion(Camera(), {.sdf_trunc_m = 0.001}), InvalidArgument);
  EXPECT_THROW(ObjectFusion(Camera(), {.icp_iterations = 0}), InvalidArgument);
  EXPECT_THROW(ObjectFusion(Camera(), {.min_fitness = 1.5}), InvalidArgument);
  EXPECT_THROW(ObjectFusion(Camera(), {.mask_erode_px = -1}), InvalidArgument);
  EXPECT_THROW(ObjectFusion(CameraIntrinsics{}), InvalidArgument);
  EXPECT_EQ(FusionParams{}.Validate().size(), 0u);
  const FusionParams bad{.voxel_m = -1, .max_depth_m = 0, .min_points = 0};
  EXPECT_EQ(bad.Validate().size(), 3u);  // every problem, not just the first
}

// ---- The reconstruct command -------------------------------------------------------------------

#if defined(RGBDHAND_CLI_PATH)
TEST(Reconstruct, CliFusesAMaskFolder) {
  test::TempDir dir("reconstruct_cli");
  const fs::path rec = dir / "box";
  std::vector<cv::Mat> masks;
  const RecordingReader reader = [&] {
    const RgbdCalibration calib = PresetCalibration(CameraPreset::kKinectV2);
    RecordingWriter writer(rec, calib);
    fs::create_directory(dir / "masks");
    for (int i = 0; i < 6; ++i) {
      const RenderedFrame f = RenderBox(i, NoDepthNoise());
      RgbdFrame frame;
      frame.depth = f.depth;
      frame.depth_unit_m = kUnit;
      frame.timestamp_us = i * 33333;
      frame.index = i;
      frame.calibration = calib;
      writer.Write(frame);
      masks.push_back(i == 3 ? cv::Mat::zeros(f.mask.size(), CV_8UC1) : f.mask);
    }
    writer.Close();
    return RecordingReader::Open(rec);
  }();
  for (int i = 0; i < reader.size(); ++i) {
    WriteImage(dir / "masks" / (reader.entries()[i].depth_file.stem().string() + ".png"), masks[i]);
  }
  const test::CliResult r = test::RunCli("reconstruct " + test::ShellQuote(rec) + " --masks " + test::ShellQuote(dir / "masks") +
                                         " --frames 1: --out " + test::ShellQuote(dir / "box.ply") + " --report " +
                                         test::ShellQuote(dir / "frames.jsonl"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("frames 5: integrated 4, skipped 1: too few object points 1"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("triangles, extent 0."), std::string::npos) << r.out;
  const PlyFile mesh = ReadPly(dir / "box.ply");
  EXPECT_GT(mesh.vertices, 500);
  EXPECT_GT(mesh.faces, 500);
  std::ifstream report(dir / "frames.jsonl");
  int lines = 0;
  for (std::string line; std::getline(report, line);) ++lines;
  EXPECT_EQ(lines, 5);

  const test::CliResult cloud = test::RunCli("-q reconstruct " + test::ShellQuote(rec) + " --masks " + test::ShellQuote(dir / "masks") +
                                             " --cloud --out " + test::ShellQuote(dir / "box_cloud.ply"));
  ASSERT_EQ(cloud.code, 0) << cloud.out;
  EXPECT_FALSE(ReadPly(dir / "box_cloud.ply").has_faces);

  // Usage errors: exit 2, nothing written.
  EXPECT_EQ(test::RunCli("reconstruct " + test::ShellQuote(rec) + " --frames 5:2 --out " + test::ShellQuote(dir / "x.ply")).code, 2);
  EXPECT_EQ(test::RunCli("reconstruct " + test::ShellQuote(rec) + " --masks " + test::ShellQuote(dir / "masks") +
                         " --mask-from ground-truth --out " + test::ShellQuote(dir / "x.ply")).code, 2);
  // No object anywhere: exit 1, nothing written.
  fs::create_directory(dir / "empty_masks");
  const test::CliResult none = test::RunCli("reconstruct " + test::ShellQuote(rec) + " --masks " + test::ShellQuote(dir / "empty_masks") +
                                            " --out " + test::ShellQuote(dir / "x.ply"));
  EXPECT_EQ(none.code, 1) << none.out;
  EXPECT_NE(none.out.find("none of the 6 frames could be integrated"), std::string::npos) << none.out;
  EXPECT_FALSE(fs::exists(dir / "x.ply"));
}

TEST(Reconstruct, CliFusesAGroundTruthHeldObject) {
  test::TempDir dir("reconstruct_gt");
  const fs::path rec = dir / "held";
  const test::CliResult synth = test::RunCli("-q synth --out " + test::ShellQuote(rec) +
                                             " --frames 10 --seed 3 --objects held --object-categories box --color-size 480x270");
  ASSERT_EQ(synth.code, 0) << synth.out;
  const test::CliResult r = test::RunCli("-q reconstruct " + test::ShellQuote(rec) + " --mask-from ground-truth --min-points 100 --out " +
                                         test::ShellQuote(dir / "held.ply"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("ground-truth object 1"), std::string::npos) << r.out;
  EXPECT_GT(ReadPly(dir / "held.ply").vertices, 100);
  // A recording without object masks says how to get them.
  const fs::path plain = dir / "plain";
  ASSERT_EQ(test::RunCli("-q synth --out " + test::ShellQuote(plain) + " --frames 2 --seed 1 --color-size 480x270").code, 0);
  const test::CliResult no_masks = test::RunCli("reconstruct " + test::ShellQuote(plain) + " --mask-from ground-truth --out " +
                                                test::ShellQuote(dir / "x.ply"));
  EXPECT_EQ(no_masks.code, 2) << no_masks.out;
  EXPECT_NE(no_masks.out.find("--objects held"), std::string::npos) << no_masks.out;
}
#endif

}  // namespace
}  // namespace rgbdhand
