#include "rgbdhand/frame_source.h"

#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <functional>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "rgbdhand/error.h"
#include "rgbdhand/fakenect.h"
#include "rgbdhand/kinect.h"
#include "rgbdhand/rosbag_writer.h"
#include "support/synthetic.h"
#include "support/error_of.h"
#include "support/temp_dir.h"

namespace rgbdhand {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

using test::ErrorOf;

std::vector<RgbdFrame> BoxFrames(const RgbdCalibration& c, int n, int64_t color_offset_us = 0) {
  std::vector<RgbdFrame> frames;
  for (int i = 0; i < n; ++i) {
    RgbdFrame f = test::BoxFrame(c, i, 1'000'000 + int64_t(i) * 33'333);
    f.color_timestamp_us = f.timestamp_us + color_offset_us;
    f.depth.at<uint16_t>(0, 0) = 0;  // a hole must stay a hole
    f.depth.at<uint16_t>(1, 1) = uint16_t(1000 + i);  // frames differ
    frames.push_back(f);
  }
  return frames;
}

std::vector<RgbdFrame> ReadAll(FrameSource& s) {
  std::vector<RgbdFrame> out;
  while (auto f = s.Next()) out.push_back(std::move(*f));
  return out;
}

std::string Joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += x + "\n";
  return s;
}

// ---- Recording folders and the base class ----------------------------------------------------

TEST(FrameSource, RecordingSourceIteratesAndReadsRandomly) {
  test::TempDir dir;
  const RgbdCalibration c = test::SmallCalibration();
  test::WriteBoxRecording(dir / "rec", c, 4);
  auto s = OpenRecordingSource(dir / "rec");
  EXPECT_EQ(s->SizeHint(), 4);
  EXPECT_TRUE(s->random_access());
  EXPECT_FALSE(s->live());
  EXPECT_THAT(s->Describe(), HasSubstr("4 frames"));
  EXPECT_EQ(s->calibration().depth.size(), cv::Size(64, 48));
  const std::vector<RgbdFrame> frames = ReadAll(*s);
  ASSERT_EQ(frames.size(), 4u);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(frames[i].index, i);
    EXPECT_EQ(cv::norm(frames[i].depth, s->Read(i).depth, cv::NORM_INF), 0.0);
  }
  EXPECT_FALSE(s->Next().has_value()) << "stays at the end";
  EXPECT_THROW(s->Read(4), InvalidArgument);
}

TEST(FrameSource, MissingRecordingIsIoError) {
  EXPECT_THROW(OpenRecordingSource("/nonexistent/recording"), IoError);
}

class CountingSource : public FrameSource {
 public:
  std::string Describe() const override { return "counting"; }
  const RgbdCalibration& calibration() const override { return calibration_; }
  std::optional<RgbdFrame> Next() override {
    Warn("warned");
    return std::nullopt;
  }

 private:
  RgbdCalibration calibration_;
};

TEST(FrameSource, DefaultReadThrowsAndWarningsAreTakenOnce) {
  CountingSource s;
  EXPECT_FALSE(s.random_access());
  EXPECT_EQ(s.SizeHint(), -1);
  EXPECT_THAT(ErrorOf<IoError>([&] { (void)s.Read(0); }), HasSubstr("no random access"));
  EXPECT_FALSE(s.Next().has_value());
  EXPECT_EQ(s.TakeWarnings(), std::vector<std::string>{"warned"});
  EXPECT_TRUE(s.TakeWarnings().empty());
}

// ---- ROS bags --------------------------------------------------------------------------------

#define RGBDHAND_REQUIRE_BAGS()                                                              \
  if (!BagSupportAvailable()) GTEST_SKIP() << "built without ROS bag support"

TEST(Bag, WithoutSupportOrFileTheErrorIsClear) {
  const std::string e = ErrorOf<IoError>([] { OpenBagSource("/nonexistent/x.bag"); });
  if (BagSupportAvailable()) {
    EXPECT_THAT(e, HasSubstr("/nonexistent/x.bag"));
    EXPECT_THAT(e, HasSubstr("does not exist"));
  } else {
    EXPECT_THAT(e, HasSubstr("install librosbag-storage-dev libsensor-msgs-dev and rebuild"));
  }
}

TEST(Bag, RoundTrip16UC1IsExactWithCameraInfo) {
  RGBDHAND_REQUIRE_BAGS();
  test::TempDir dir;
  const RgbdCalibration c = test::SmallCalibration();
  const auto frames = BoxFrames(c, 5);
  WriteBag(dir / "a.bag", frames);
  auto s = OpenBagSource(dir / "a.bag");
  EXPECT_EQ(s->SizeHint(), 5);
  EXPECT_THAT(s->Describe(), HasSubstr("/camera/depth/image_raw"));
  EXPECT_THAT(s->Describe(), HasSubstr("/camera/rgb/image_raw"));
  const RgbdCalibration& got = s->calibration();
  EXPECT_DOUBLE_EQ(got.depth.fx, c.depth.fx);
  EXPECT_DOUBLE_EQ(got.depth.cy, c.depth.cy);
  EXPECT_EQ(got.depth.size(), c.depth.size());
  EXPECT_DOUBLE_EQ(got.color.fy, c.color.fy);
  EXPECT_EQ(got.color.size(), c.color.size());
  EXPECT_TRUE(got.depth_to_color.IsIdentity()) << "CameraInfo has no extrinsics";
  const auto read = ReadAll(*s);
  ASSERT_EQ(read.size(), 5u);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(read[i].index, i);
    EXPECT_EQ(read[i].timestamp_us, frames[i].timestamp_us);
    EXPECT_EQ(cv::norm(read[i].depth, frames[i].depth, cv::NORM_INF), 0.0);
    ASSERT_TRUE(read[i].has_color());
    EXPECT_EQ(cv::norm(read[i].color, frames[i].color, cv::NORM_INF), 0.0);
    EXPECT_EQ(read[i].color_timestamp_us, frames[i].color_timestamp_us);
  }
  EXPECT_THAT(Joined(s->TakeWarnings()), HasSubstr("extrinsics"));
}

TEST(Bag, Depth32FC1IsWithinOneMillimetreAndHolesStayHoles) {
  RGBDHAND_REQUIRE_BAGS();
  test::TempDir dir;
  const RgbdCalibration c = test::SmallCalibration({}, 0.0002);  // TUM units: converted to mm
  auto frames = BoxFrames(c, 3);
  WriteBag(dir / "f.bag", frames, {.depth_encoding = BagDepthEncoding::k32FC1, .color_encoding = BagColorEncoding::kRgb8});
  auto s = OpenBagSource(dir / "f.bag");
  EXPECT_DOUBLE_EQ(s->calibration().depth_unit_m, 0.001);
  const auto read = ReadAll(*s);
  ASSERT_EQ(read.size(), 3u);
  for (size_t i = 0; i < read.size(); ++i) {
    cv::Mat expect_mm;
    frames[i].depth.convertTo(expect_mm, CV_32F, 0.2);
    cv::Mat got;
    read[i].depth.convertTo(got, CV_32F);
    EXPECT_LE(cv::norm(got, expect_mm, cv::NORM_INF), 1.0);
    EXPECT_EQ(read[i].depth.at<uint16_t>(0, 0), 0);
    EXPECT_EQ(cv::norm(read[i].color, frames[i].color, cv::NORM_INF), 0.0) << "rgb8 back to BGR";
  }
}

TEST(Bag, CompressedColourRoundTrips) {
  RGBDHAND_REQUIRE_BAGS();
  test::TempDir dir;
  const auto frames = BoxFrames(test::SmallCalibration(), 2);
  WriteBag(dir / "png.bag", frames, {.color_topic = "/camera/rgb/image_raw/compressed", .color_encoding = BagColorEncoding::kPng});
  WriteBag(dir / "jpg.bag", frames, {.color_topic = "/camera/rgb/image_raw/compressed", .color_encoding = BagColorEncoding::kJpeg});
  const auto png = ReadAll(*OpenBagSource(dir / "png.bag"));
  const auto jpg = ReadAll(*OpenBagSource(dir / "jpg.bag"));
  ASSERT_EQ(png.size(), 2u);
  ASSERT_EQ(jpg.size(), 2u);
  EXPECT_EQ(cv::norm(png[1].color, frames[1].color, cv::NORM_INF), 0.0);
  EXPECT_LT(cv::norm(jpg[1].color, frames[1].color, cv::NORM_L1) / double(frames[1].color.total() * 3), 4.0);
}

TEST(Bag, Lz4BagReads) {
  RGBDHAND_REQUIRE_BAGS();
  test::TempDir dir;
  const auto frames = BoxFrames(test::SmallCalibration(), 3);
  WriteBag(dir / "lz4.bag", frames, {.lz4 = true});
  const auto read = ReadAll(*OpenBagSource(dir / "lz4.bag"));
  ASSERT_EQ(read.size(), 3u);
  EXPECT_EQ(cv::norm(read[2].depth, frames[2].depth, cv::NORM_INF), 0.0);
}

TEST(Bag, FindsRenamedTopicsAndTheirCameraInfo) {
  RGBDHAND_REQUIRE_BAGS();
  test::TempDir dir;
  RgbdCalibration c = test::SmallCalibration();
  c.depth.fx = 77;
  auto frames = BoxFrames(c, 2);
  for (auto& f : frames) f.calibration = c;
  WriteBag(dir / "r.bag", frames, {.depth_topic = "/kinect/d/img", .depth_info_topic = "/kinect/d/info",
                                   .color_topic = "/kinect/c/img", .color_info_topic = "/kinect/c/info"});
  auto s = OpenBagSource(dir / "r.bag");
  EXPECT_THAT(s->Describe(), HasSubstr("/kinect/d/img"));
  EXPECT_THAT(s->Describe(), HasSubstr("/kinect/c/img"));
  EXPECT_THAT(s->Describe(), HasSubstr("info /kinect/d/info"));
  EXPECT_DOUBLE_EQ(s->calibration().depth.fx, 77);
  EXPECT_EQ(ReadAll(*s).size(), 2u);
}

TEST(Bag, AmbiguousDepthTopicsNameTheCandidatesAndTheFlag) {
  RGBDHAND_REQUIRE_BAGS();
  test::TempDir dir;
  const auto frames = BoxFrames(test::SmallCalibration(), 2);
  WriteBag(dir / "two.bag", frames, {.depth_topic = "/a/depth", .depth_info_topic = "/a/camera_info"});
  WriteBag(dir / "two.bag", frames, {.depth_topic = "/b/depth", .depth_info_topic = "", .color_topic = "",
                                     .color_info_topic = "", .append = true});
  const std::string e = ErrorOf<IoError>([&] { OpenBagSource(dir / "two.bag"); });
  EXPECT_THAT(e, HasSubstr("/a/depth"));
  EXPECT_THAT(e, HasSubstr("/b/depth"));
  EXPECT_THAT(e, HasSubstr("--depth-topic"));
  auto s = OpenBagSource(dir / "two.bag", {.depth_topic = "/b/depth"});
  EXPECT_EQ(ReadAll(*s).size(), 2u);
  const std::string missing = ErrorOf<IoError>([&] { OpenBagSource(dir / "two.bag", {.depth_topic = "/c"}); });
  EXPECT_THAT(missing, HasSubstr("--depth-topic /c is not in the bag"));
}

TEST(Bag, AmbiguousColourTopicsNameTheFlagAndNoneGivesDepthOnly) {
  RGBDHAND_REQUIRE_BAGS();
  test::TempDir dir;
  const auto frames = BoxFrames(test::SmallCalibration(), 2);
  WriteBag(dir / "c.bag", frames);
  WriteBag(dir / "c.bag", frames, {.depth_topic = "/camera/depth/image_raw", .depth_info_topic = "",
                                   .color_topic = "/camera/rgb/image_raw/compressed", .color_info_topic = "",
                                   .color_encoding = BagColorEncoding::kPng, .append = true});
  // The depth topic now has two messages per frame; pick depth-only to read it.
  const std::string e = ErrorOf<IoError>([&] { OpenBagSource(dir / "c.bag"); });
  EXPECT_THAT(e, HasSubstr("--color-topic"));
  EXPECT_THAT(e, HasSubstr("/camera/rgb/image_raw/compressed"));
  auto s = OpenBagSource(dir / "c.bag", {.color_topic = "none"});
  const auto read = ReadAll(*s);
  ASSERT_FALSE(read.empty());
  EXPECT_FALSE(read[0].has_color());
}

TEST(Bag, PairsColourByNearestTimestampWithinDrift) {
  RGBDHAND_REQUIRE_BAGS();
  test::TempDir dir;
  WriteBag(dir / "near.bag", BoxFrames(test::SmallCalibration(), 3, 5'000));
  WriteBag(dir / "far.bag", BoxFrames(test::SmallCalibration(), 3, 15'000));
  const auto near = ReadAll(*OpenBagSource(dir / "near.bag"));
  ASSERT_EQ(near.size(), 3u);
  EXPECT_TRUE(near[1].has_color());
  EXPECT_EQ(near[1].color_timestamp_us - near[1].timestamp_us, 5'000);
  auto far = OpenBagSource(dir / "far.bag", {.max_drift_us = 10'000});
  const auto far_frames = ReadAll(*far);
  ASSERT_EQ(far_frames.size(), 3u);
  EXPECT_FALSE(far_frames[1].has_color());
  EXPECT_THAT(Joined(far->TakeWarnings()), HasSubstr("no colour within 10000 us"));
  EXPECT_THROW(OpenBagSource(dir / "far.bag", {.max_drift_us = -1}), InvalidArgument);
}

TEST(Bag, WithoutCameraInfoA640x480BagGetsTheKinectPreset) {
  RGBDHAND_REQUIRE_BAGS();
  test::TempDir dir;
  RgbdFrame f;
  f.depth = cv::Mat(480, 640, CV_16UC1, cv::Scalar(1200));
  f.timestamp_us = 5'000'000;
  WriteBag(dir / "k.bag", {f}, {.depth_info_topic = ""});
  auto s = OpenBagSource(dir / "k.bag");
  EXPECT_EQ(s->calibration().name, "kinect_v1");
  EXPECT_THAT(Joined(s->TakeWarnings()), HasSubstr("assuming preset kinect_v1"));
  const auto read = ReadAll(*s);
  ASSERT_EQ(read.size(), 1u);
  EXPECT_FALSE(read[0].has_color());
}

TEST(Bag, DepthOfAnotherSizeIsRefusedNamingTheFrame) {
  RGBDHAND_REQUIRE_BAGS();
  test::TempDir dir;
  auto frames = BoxFrames(test::SmallCalibration(), 3);
  cv::resize(frames[2].depth, frames[2].depth, {32, 24}, 0, 0, cv::INTER_NEAREST);
  WriteBag(dir / "s.bag", frames);
  auto s = OpenBagSource(dir / "s.bag");
  ASSERT_TRUE(s->Next().has_value());
  ASSERT_TRUE(s->Next().has_value());
  const std::string e = ErrorOf<IoError>([&] { s->Next(); });
  EXPECT_THAT(e, HasSubstr("frame 2"));
  EXPECT_THAT(e, HasSubstr("32x24"));
}

TEST(Bag, TruncatedBagDeliversTheFramesBeforeTheFaultThenThrows) {
  RGBDHAND_REQUIRE_BAGS();
  test::TempDir dir;
  const auto frames = BoxFrames(test::SmallCalibration(), 10);
  const fs::path bag = dir / "t.bag";
  WriteBag(bag, frames);
  fs::resize_file(bag, fs::file_size(bag) * 6 / 10);
  auto s = OpenBagSource(bag);
  EXPECT_THAT(Joined(s->TakeWarnings()), HasSubstr("truncated"));
  std::vector<RgbdFrame> read;
  const std::string e = ErrorOf<IoError>([&] {
    while (auto f = s->Next()) read.push_back(std::move(*f));
  });
  EXPECT_THAT(e, HasSubstr(bag.string()));
  EXPECT_THAT(e, HasSubstr("message"));
  ASSERT_GE(read.size(), 3u);
  EXPECT_LT(read.size(), 10u);
  for (size_t i = 0; i < read.size(); ++i) {
    EXPECT_EQ(cv::norm(read[i].depth, frames[i].depth, cv::NORM_INF), 0.0) << i;
  }
}

TEST(Bag, NotABagIsIoError) {
  RGBDHAND_REQUIRE_BAGS();
  test::TempDir dir;
  std::ofstream(dir / "x.bag") << "hello";
  EXPECT_THAT(ErrorOf<IoError>([&] { OpenBagSource(dir / "x.bag"); }), HasSubstr("is not a ROS bag"));
  WriteBag(dir / "e.bag", {});
  EXPECT_THAT(ErrorOf<IoError>([&] { OpenBagSource(dir / "e.bag"); }), HasSubstr("no messages"));
}

TEST(Bag, WriterRejectsWrongTypes) {
  RGBDHAND_REQUIRE_BAGS();
  test::TempDir dir;
  RgbdFrame f;
  f.depth = cv::Mat(4, 4, CV_8UC1, cv::Scalar(1));
  EXPECT_THROW(WriteBag(dir / "w.bag", {f}), InvalidArgument);
}

// ---- Kinect v1 through fakenect --------------------------------------------------------------

const char* const kFakenectLibDir = "/usr/lib/x86_64-linux-gnu/fakenect";

std::vector<RgbdFrame> KinectFrames() {
  std::vector<RgbdFrame> frames;
  for (int i = 0; i < 3; ++i) {
    RgbdFrame f;
    f.depth = test::BoxOnPlaneDepth({640, 480}, {200 + 20 * i, 150, 160, 140}, 0.8, 1.9, 0.001);
    f.depth(cv::Rect(0, 0, 40, 30)).setTo(0);
    f.color = test::CoordinateColor({640, 480});
    f.color.at<cv::Vec3b>(10, 10 + i) = {0, 0, 255};
    f.timestamp_us = 2'000'000 + int64_t(i) * 33'333;
    frames.push_back(f);
  }
  return frames;
}

TEST(Fakenect, RawDisparityInverseRoundTrips) {
  for (int raw = 0; raw < 1000; ++raw) {
    EXPECT_EQ(KinectMetresToRawDisparity(KinectRawDisparityToMetres(raw)), raw) << raw;
  }
  EXPECT_EQ(KinectMetresToRawDisparity(0), 2047);
  EXPECT_EQ(KinectMetresToRawDisparity(0.1), 2047) << "nearer than the Kinect sees";
  EXPECT_EQ(KinectMetresToRawDisparity(std::nan("")), 2047);
}

TEST(Fakenect, WriterWritesTheLayoutFakenectReads) {
  test::TempDir dir;
  WriteFakenectReplay(dir / "replay", KinectFrames());
  std::ifstream index(dir / "replay" / "INDEX.txt");
  std::string line;
  std::vector<std::string> lines;
  while (std::getline(index, line)) lines.push_back(line);
  ASSERT_EQ(lines.size(), 6u);
  EXPECT_EQ(lines[0].rfind("d-2.000000-", 0), 0u) << lines[0];
  EXPECT_EQ(lines[1].rfind("r-2.000000-", 0), 0u) << lines[1];
  EXPECT_EQ(fs::file_size(dir / "replay" / lines[0]), std::string("P5 640 480 65535\n").size() + 640 * 480 * 2);
  EXPECT_EQ(fs::file_size(dir / "replay" / lines[1]), std::string("P6 640 480 255\n").size() + 640 * 480 * 3);
  auto frames = KinectFrames();
  frames[1].color = cv::Mat();
  EXPECT_THROW(WriteFakenectReplay(dir / "bad", frames), InvalidArgument);
  frames = KinectFrames();
  frames[0].depth = cv::Mat(48, 64, CV_16UC1);
  EXPECT_THROW(WriteFakenectReplay(dir / "bad", frames), InvalidArgument);
}

// Runs in a child process started by ReplaysThroughTheLiveKinectPath, with fakenect preloaded;
// skipped otherwise.
TEST(FakenectChild, ReadsReplay) {
  if (std::getenv("RGBDHAND_FAKENECT_CHILD") == nullptr) GTEST_SKIP() << "runs only as the fakenect child";
  const auto frames = KinectFrames();
  auto s = OpenCameraSource({.kind = CameraKind::kKinect1, .max_frames = int(frames.size()), .timeout_s = 20});
  EXPECT_TRUE(s->live());
  EXPECT_EQ(s->calibration().name, "kinect_v1");
  for (size_t i = 0; i < frames.size(); ++i) {
    const auto f = s->Next();
    ASSERT_TRUE(f.has_value()) << i;
    EXPECT_EQ(f->index, int(i));
    ASSERT_EQ(f->depth.type(), CV_16UC1);
    ASSERT_EQ(f->depth.size(), cv::Size(640, 480));
    int worst_excess = 0;
    for (int r = 0; r < 480; ++r) {
      for (int c = 0; c < 640; ++c) {
        const int want = frames[i].depth.at<uint16_t>(r, c);
        const int got = f->depth.at<uint16_t>(r, c);
        if (want == 0) {
          worst_excess = std::max(worst_excess, got == 0 ? 0 : 100000);
          continue;
        }
        // Half the step between neighbouring raw values at this depth, plus rounding to mm.
        const double step_mm = 1000 * 0.0030711016 * (want / 1000.0) * (want / 1000.0);
        worst_excess = std::max(worst_excess, int(std::abs(got - want) - (step_mm / 2 + 1)));
      }
    }
    EXPECT_LE(worst_excess, 0) << "frame " << i << ": depth outside the 11-bit quantisation";
    ASSERT_EQ(f->color.type(), CV_8UC3);
    EXPECT_EQ(cv::norm(f->color, frames[i].color, cv::NORM_INF), 0.0) << i;
  }
  EXPECT_FALSE(s->Next().has_value()) << "max_frames reached";
}

TEST(Fakenect, ReplaysThroughTheLiveKinectPath) {
  if (!CameraSupportAvailable(CameraKind::kKinect1)) GTEST_SKIP() << "built without libfreenect";
  if (!fs::exists(fs::path(kFakenectLibDir) / "libfreenect.so.0.5")) GTEST_SKIP() << "fakenect not installed";
  test::TempDir dir;
  WriteFakenectReplay(dir / "replay", KinectFrames());
  const fs::path self = fs::read_symlink("/proc/self/exe");
  const fs::path log = dir / "child.log";
  const std::string command = std::string("env LD_LIBRARY_PATH=") + kFakenectLibDir + " FAKENECT_PATH='" +
                              (dir / "replay").string() + "' RGBDHAND_FAKENECT_CHILD=1 timeout 120 '" + self.string() +
                              "' --gtest_filter=FakenectChild.ReadsReplay > '" + log.string() + "' 2>&1";
  const int rc = std::system(command.c_str());
  std::stringstream out;
  out << std::ifstream(log).rdbuf();
  ASSERT_TRUE(WIFEXITED(rc)) << out.str();
  EXPECT_EQ(WEXITSTATUS(rc), 0) << out.str();
  EXPECT_THAT(out.str(), HasSubstr("[  PASSED  ] 1 test"));
  EXPECT_THAT(out.str(), ::testing::Not(HasSubstr("SKIPPED")));
}

// ---- Cameras without devices -----------------------------------------------------------------

TEST(Camera, NoKinectGivesAClearError) {
  if (std::getenv("FAKENECT_PATH") != nullptr) GTEST_SKIP() << "running under fakenect";
  std::string e;
  try {
    auto s = OpenCameraSource({.kind = CameraKind::kKinect1, .timeout_s = 1});
    GTEST_SKIP() << "a Kinect v1 is attached: " << s->Describe();
  } catch (const IoError& err) {
    e = err.what();
  }
  if (CameraSupportAvailable(CameraKind::kKinect1)) {
    EXPECT_THAT(e, HasSubstr("no Kinect v1 found (libfreenect sees 0 devices)"));
  } else {
    EXPECT_THAT(e, HasSubstr("install libfreenect-dev"));
  }
}

TEST(Camera, NoOpenNI2DeviceGivesAClearError) {
  std::string e;
  try {
    auto s = OpenCameraSource({.kind = CameraKind::kOpenNI2, .timeout_s = 1});
    GTEST_SKIP() << "an OpenNI2 device is attached: " << s->Describe();
  } catch (const IoError& err) {
    e = err.what();
  }
  if (CameraSupportAvailable(CameraKind::kOpenNI2)) {
    EXPECT_THAT(e, HasSubstr("no OpenNI2 device found"));
  } else {
    EXPECT_THAT(e, HasSubstr("install libopenni2-dev"));
  }
}

TEST(Camera, MissingOniFileIsIoError) {
  const std::string e = ErrorOf<IoError>(
      [] { OpenCameraSource({.kind = CameraKind::kOpenNI2, .uri = "/nonexistent/take.oni"}); });
  if (CameraSupportAvailable(CameraKind::kOpenNI2)) {
    EXPECT_THAT(e, HasSubstr("OpenNI2 recording /nonexistent/take.oni does not exist"));
  } else {
    EXPECT_THAT(e, HasSubstr("install libopenni2-dev"));
  }
}

TEST(Camera, NonPositiveTimeoutIsInvalidArgument) {
  EXPECT_THROW(OpenCameraSource({.kind = CameraKind::kKinect1, .timeout_s = 0}), InvalidArgument);
}

}  // namespace
}  // namespace rgbdhand
