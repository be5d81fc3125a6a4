#include "rgbdhand/recording.h"

#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "rgbdhand/calibration_io.h"
#include "rgbdhand/error.h"
#include "rgbdhand/image_io.h"
#include "support/synthetic.h"
#include "support/error_of.h"
#include "support/temp_dir.h"

namespace rgbdhand {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

using test::ErrorOf;

TEST(Recording, WriteReadRoundTripIsExact) {
  test::TempDir dir;
  const RgbdCalibration c = test::SmallCalibration({}, 0.0005);
  test::WriteBoxRecording(dir / "rec", c, 4, {0}, true);
  const RecordingReader r = RecordingReader::Open(dir / "rec");
  const RecordingInfo& info = r.info();
  EXPECT_EQ(info.layout, RecordingLayout::kTum);
  EXPECT_EQ(r.size(), 4);
  EXPECT_TRUE(info.has_color);
  EXPECT_EQ(info.depth_size, cv::Size(64, 48));
  EXPECT_EQ(info.color_size, cv::Size(128, 96));
  EXPECT_EQ(info.calibration_source, "calibration.yml");
  EXPECT_DOUBLE_EQ(info.calibration.depth_unit_m, 0.0005) << "calibration overrides TUM's 1/5000";
  EXPECT_NEAR(info.rate_hz, 30.0, 0.01);
  EXPECT_TRUE(info.has_ground_truth);
  for (int i = 0; i < 4; ++i) {
    const RgbdFrame f = r.Read(i);
    const RgbdFrame expect = test::BoxFrame(c, i, 1'000'000 + int64_t(i) * 33'333);
    EXPECT_EQ(cv::norm(f.depth, expect.depth, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(f.color, expect.color, cv::NORM_INF), 0.0);
    EXPECT_EQ(f.timestamp_us, expect.timestamp_us);
    EXPECT_EQ(f.index, i);
    EXPECT_DOUBLE_EQ(f.depth_unit_m, 0.0005);
    EXPECT_EQ(r.GroundTruth(i).value(), "{\"frame\":" + std::to_string(i) + "}");
  }
  EXPECT_THROW(r.Read(4), InvalidArgument);
  EXPECT_THROW(r.Read(-1), InvalidArgument);
}

TEST(Recording, JitteredColourIsPairedAndReported) {
  test::TempDir dir;
  const RgbdCalibration c = test::SmallCalibration();
  test::WriteBoxRecording(dir / "rec", c, 6, {3000, -7000, 12000, -1000});
  const RecordingReader r = RecordingReader::Open(dir / "rec");
  EXPECT_EQ(r.size(), 6);
  EXPECT_EQ(r.info().pairing.max_abs_drift_us, 12000);
  EXPECT_EQ(r.Read(1).color_timestamp_us - r.Read(1).timestamp_us, -7000);
  // With a 10 ms limit the 12 ms frame cannot pair: it is counted, not silently lost.
  const RecordingReader strict = RecordingReader::Open(dir / "rec", {.max_drift_us = 10000});
  EXPECT_EQ(strict.size(), 5);
  EXPECT_EQ(strict.info().pairing.unpaired_depth, 1);
  EXPECT_EQ(strict.info().pairing.unpaired_color, 1);
}

TEST(Recording, TumWithoutCalibrationAssumesPresetAndTumUnits) {
  test::TempDir dir;
  fs::create_directories(dir / "tum" / "depth");
  fs::create_directories(dir / "tum" / "rgb");
  std::ofstream depth_list(dir / "tum" / "depth.txt"), rgb_list(dir / "tum" / "rgb.txt");
  depth_list << "# depth maps\n# timestamp filename\n";
  rgb_list << "# color images\n";
  for (int i = 0; i < 3; ++i) {
    const std::string t = "1305031102." + std::to_string(160407 + i * 33333);
    cv::imwrite((dir / "tum" / "depth" / (t + ".png")).string(), cv::Mat(480, 640, CV_16UC1, cv::Scalar(5000)));
    cv::imwrite((dir / "tum" / "rgb" / (t + ".png")).string(), cv::Mat(480, 640, CV_8UC3, cv::Scalar(1, 2, 3)));
    depth_list << t << " depth/" << t << ".png\n";
    rgb_list << t << " rgb/" << t << ".png\n";
  }
  depth_list.close();
  rgb_list.close();
  const RecordingReader r = RecordingReader::Open(dir / "tum");
  EXPECT_EQ(r.size(), 3);
  EXPECT_THAT(r.info().calibration_source, HasSubstr("assumed preset kinect_v1"));
  EXPECT_THAT(r.info().calibration_source, HasSubstr("1/5000"));
  EXPECT_DOUBLE_EQ(r.Read(0).depth_unit_m, 0.0002);
  EXPECT_EQ(r.Read(1).timestamp_us, 1305031102'193740LL);
  const RecordingReader k2 = RecordingReader::Open(dir / "tum", {.calibration = "tum_fr3"});
  EXPECT_EQ(k2.info().calibration.name, "tum_fr3");
  EXPECT_THAT(k2.info().calibration_source, HasSubstr("--calibration tum_fr3"));
}

TEST(Recording, MalformedTumListNamesFileAndLine) {
  test::TempDir dir;
  test::WriteBoxRecording(dir / "rec", test::SmallCalibration(), 2);
  std::ofstream(dir / "rec" / "depth.txt", std::ios::app) << "12.5x depth/000000.png\n";
  const std::string m = ErrorOf<IoError>([&] { RecordingReader::Open(dir / "rec"); });
  EXPECT_THAT(m, HasSubstr("depth.txt line 6"));
  EXPECT_THAT(m, HasSubstr("12.5x"));
  std::ofstream(dir / "rec" / "depth.txt") << "1.0 depth/000000.png extra\n";
  EXPECT_THROW(RecordingReader::Open(dir / "rec"), IoError);
}

TEST(Recording, TruncatedRecordingIsRefusedWithACount) {
  test::TempDir dir;
  test::WriteBoxRecording(dir / "rec", test::SmallCalibration(), 5);
  fs::remove(dir / "rec" / "depth" / "000003.png");
  fs::remove(dir / "rec" / "depth" / "000004.png");
  const std::string m = ErrorOf<IoError>([&] { RecordingReader::Open(dir / "rec"); });
  EXPECT_THAT(m, HasSubstr("2 do not exist"));
  EXPECT_THAT(m, HasSubstr("000003.png"));
}

// Issue 10: a list of a million files that are not there is refused with one message, quickly and
// without holding a million entries.
TEST(Recording, AMillionMissingFilesAreRefusedWithOneMessage) {
  test::TempDir dir;
  test::WriteBoxRecording(dir / "rec", test::SmallCalibration(), 1);
  {
    std::ofstream list(dir / "rec" / "depth.txt");
    for (int i = 0; i < 1'000'000; ++i) list << i << ".0 depth/missing" << i << ".png\n";
  }
  const std::string m = ErrorOf<IoError>([&] { RecordingReader::Open(dir / "rec"); });
  EXPECT_THAT(m, HasSubstr("lists 1000000 files of which 1000000 do not exist"));
  EXPECT_THAT(m, HasSubstr("missing0.png (line 1)"));
}

TEST(Recording, FrameThatChangedTypeOrSizeIsAnIoErrorOnRead) {
  test::TempDir dir;
  test::WriteBoxRecording(dir / "rec", test::SmallCalibration(), 3);
  cv::imwrite((dir / "rec" / "depth" / "000001.png").string(), cv::Mat(48, 64, CV_8UC1, cv::Scalar(3)));
  cv::imwrite((dir / "rec" / "depth" / "000002.png").string(), cv::Mat(40, 64, CV_16UC1, cv::Scalar(3)));
  const RecordingReader r = RecordingReader::Open(dir / "rec");
  EXPECT_THAT(ErrorOf<IoError>([&] { r.Read(1); }), HasSubstr("000001.png: expected 16-bit"));
  EXPECT_THAT(ErrorOf<IoError>([&] { r.Read(2); }), HasSubstr("64x40"));
}

TEST(Recording, ColourContradictingTheCalibrationIsRefused) {
  test::TempDir dir;
  test::WriteBoxRecording(dir / "rec", test::SmallCalibration(), 2);
  RgbdCalibration other = test::SmallCalibration();
  other.color.width = 256;
  other.color.cx = 127.5;
  WriteCalibration(dir / "other.yml", other);
  const std::string m = ErrorOf<IoError>(
      [&] { RecordingReader::Open(dir / "rec", {.calibration = (dir / "other.yml").string()}); });
  EXPECT_THAT(m, HasSubstr("colour image"));
  EXPECT_THAT(m, HasSubstr("128x96"));
  EXPECT_THAT(m, HasSubstr("256x96"));
}

TEST(Recording, CalibrationWithBadFocalLengthIsRefused) {
  test::TempDir dir;
  test::WriteBoxRecording(dir / "rec", test::SmallCalibration(), 1);
  std::string yaml = ReadTextFile(dir / "rec" / "calibration.yml");
  yaml.replace(yaml.find("fx: "), 4, "fx: -");
  std::ofstream(dir / "rec" / "calibration.yml") << yaml;
  EXPECT_THAT(ErrorOf<IoError>([&] { RecordingReader::Open(dir / "rec"); }), HasSubstr("depth.fx must be > 0"));
}

TEST(Recording, PairFolderLayouts) {
  test::TempDir dir;
  fs::create_directories(dir / "a" / "depth");
  fs::create_directories(dir / "a" / "color");
  fs::create_directories(dir / "b");
  for (int i : {2, 10, 1}) {  // numeric stems sort by value
    const cv::Mat d(424, 512, CV_16UC1, cv::Scalar(1000 + i));
    WriteImage(dir / "a" / "depth" / (std::to_string(i) + ".png"), d);
    WriteImage(dir / "b" / ("f" + std::to_string(i) + "_depth.png"), d);
    if (i != 10) {
      WriteImage(dir / "a" / "color" / (std::to_string(i) + ".png"), cv::Mat(1080, 1920, CV_8UC3, cv::Scalar(i)));
      WriteImage(dir / "b" / ("f" + std::to_string(i) + "_color.png"), cv::Mat(540, 960, CV_8UC3, cv::Scalar(i)));
    }
  }
  const RecordingReader a = RecordingReader::Open(dir / "a");
  EXPECT_EQ(a.info().layout, RecordingLayout::kPairFolder);
  ASSERT_EQ(a.size(), 2);
  EXPECT_EQ(a.info().pairing.unpaired_depth, 1) << "10.png has no colour";
  EXPECT_EQ(a.Read(0).depth.at<uint16_t>(0, 0), 1001);
  EXPECT_EQ(a.Read(1).depth.at<uint16_t>(0, 0), 1002);
  EXPECT_THAT(a.info().calibration_source, HasSubstr("assumed preset kinect_v2"));
  const RecordingReader b = RecordingReader::Open(dir / "b");
  ASSERT_EQ(b.size(), 2);
  EXPECT_EQ(b.info().color_size, cv::Size(960, 540));
  EXPECT_THAT(b.info().calibration_source, HasSubstr("scaled to 960x540"));
  EXPECT_NEAR(b.info().calibration.color.fx, 1081.37 / 2, 1e-9);
  EXPECT_EQ(b.Read(1).color.at<cv::Vec3b>(0, 0)[0], 2);
}

TEST(Recording, SinglePairAndDepthOnlyInputs) {
  test::TempDir dir;
  WriteImage(dir / "d.png", cv::Mat(480, 640, CV_16UC1, cv::Scalar(900)));
  WriteImage(dir / "c.png", cv::Mat(480, 640, CV_8UC3, cv::Scalar(4, 5, 6)));
  const RecordingReader depth_only = RecordingReader::Open(dir / "d.png");
  EXPECT_EQ(depth_only.size(), 1);
  EXPECT_FALSE(depth_only.info().has_color);
  EXPECT_TRUE(depth_only.Read(0).color.empty());
  const RecordingReader pair = RecordingReader::Open(dir / "d.png", {.color_path = dir / "c.png"});
  EXPECT_EQ(pair.info().layout, RecordingLayout::kSinglePair);
  EXPECT_EQ(pair.Read(0).color.at<cv::Vec3b>(0, 0), cv::Vec3b(4, 5, 6));
  EXPECT_THROW(RecordingReader::Open(dir / "d.png", {.color_path = dir / "none.png"}), IoError);
  WriteImage(dir / "odd.png", cv::Mat(100, 120, CV_16UC1, cv::Scalar(900)));
  EXPECT_THAT(RecordingReader::Open(dir / "odd.png").info().calibration_source, HasSubstr("generic"));
  WriteImage(dir / "eight.png", cv::Mat(480, 640, CV_8UC1, cv::Scalar(9)));
  EXPECT_THAT(ErrorOf<IoError>([&] { RecordingReader::Open(dir / "eight.png"); }),
              HasSubstr("expected 16-bit"));
  EXPECT_THROW(RecordingReader::Open(dir / "missing"), IoError);
  fs::create_directories(dir / "empty");
  EXPECT_THAT(ErrorOf<IoError>([&] { RecordingReader::Open(dir / "empty"); }), HasSubstr("not a recording"));
}

TEST(Recording, DepthOnlyTumRecording) {
  test::TempDir dir;
  const RgbdCalibration c = test::SmallCalibration();
  {
    RecordingWriter w(dir / "rec", c);
    RgbdFrame f = test::BoxFrame(c, 0, 0);
    f.color = cv::Mat();
    w.Write(f);
    w.Close();
  }
  EXPECT_FALSE(fs::exists(dir / "rec" / "rgb.txt"));
  const RecordingReader r = RecordingReader::Open(dir / "rec");
  EXPECT_FALSE(r.info().has_color);
  EXPECT_EQ(r.size(), 1);
}

TEST(Recording, WriterIsAtomicAndRefusesToClobber) {
  test::TempDir dir;
  const RgbdCalibration c = test::SmallCalibration();
  {
    RecordingWriter w(dir / "rec", c);
    w.Write(test::BoxFrame(c, 0, 0));
    EXPECT_FALSE(fs::exists(dir / "rec")) << "nothing appears under the target name before Close()";
  }  // destroyed without Close(): as if the program had failed
  EXPECT_FALSE(fs::exists(dir / "rec"));
  int leftovers = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir.path())) ++leftovers;
  EXPECT_EQ(leftovers, 0) << "the temporary folder must be removed";

  test::WriteBoxRecording(dir / "rec", c, 1);
  EXPECT_THAT(ErrorOf<IoError>([&] { RecordingWriter w(dir / "rec", c); }), HasSubstr("already exists"));
  {
    RecordingWriter w(dir / "rec", c, {.overwrite = true});
    for (int i = 0; i < 3; ++i) w.Write(test::BoxFrame(c, i, i * 100000));
    w.Close();
  }
  EXPECT_EQ(RecordingReader::Open(dir / "rec").size(), 3);
}

TEST(Recording, WriterValidatesFrames) {
  test::TempDir dir;
  const RgbdCalibration c = test::SmallCalibration();
  RecordingWriter w(dir / "rec", c);
  RgbdFrame f = test::BoxFrame(c, 0, 0);
  RgbdFrame wrong_size = f;
  wrong_size.depth = cv::Mat(10, 10, CV_16UC1);
  EXPECT_THROW(w.Write(wrong_size), InvalidArgument);
  RgbdFrame wrong_type = f;
  wrong_type.color = cv::Mat(96, 128, CV_8UC1);
  EXPECT_THROW(w.Write(wrong_type), InvalidArgument);
  EXPECT_THROW(w.Write(f, "{\n}"), InvalidArgument);
  EXPECT_THROW(w.WriteExtraImage("../escape.png", cv::Mat(2, 2, CV_8UC1)), InvalidArgument);
  EXPECT_THROW(w.Close(), InvalidArgument) << "an empty recording is not written";
  w.Write(f);
  w.WriteExtraImage("hand_masks/000000.png", cv::Mat(48, 64, CV_8UC1, cv::Scalar(1)));
  w.Close();
  EXPECT_TRUE(fs::exists(dir / "rec" / "hand_masks" / "000000.png"));
  EXPECT_THROW(RecordingWriter(dir / "rec" / "depth" / "000000.png" / "x", c), IoError);
}

TEST(Recording, GroundTruthLineCountMustMatch) {
  test::TempDir dir;
  test::WriteBoxRecording(dir / "rec", test::SmallCalibration(), 3, {0}, true);
  std::ofstream(dir / "rec" / "groundtruth.jsonl") << "{}\n{}\n";
  EXPECT_THAT(ErrorOf<IoError>([&] { RecordingReader::Open(dir / "rec"); }), HasSubstr("2 lines for 3"));
}

}  // namespace
}  // namespace rgbdhand
