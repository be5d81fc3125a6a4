#include "rgbdhand/image_io.h"

#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "rgbdhand/error.h"
#include "support/error_of.h"
#include "support/temp_dir.h"

namespace rgbdhand {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

constexpr auto ErrorOf = [](const std::function<void()>& f) { return test::ErrorOf<IoError>(f); };


int FilesIn(const fs::path& dir) {
  int n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++n;
  return n;
}

TEST(ImageIo, DepthRoundTripIsExact) {
  test::TempDir dir;
  cv::Mat d(7, 9, CV_16UC1);
  cv::randu(d, 0, 65535);
  WriteImage(dir / "d.png", d);
  const cv::Mat back = ReadDepthImage(dir / "d.png");
  EXPECT_EQ(cv::norm(d, back, cv::NORM_INF), 0.0);
  EXPECT_EQ(FilesIn(dir.path()), 1) << "no temporary file may be left behind";
}

TEST(ImageIo, EightBitDepthIsRefusedWithTheFileName) {
  test::TempDir dir;
  cv::imwrite((dir / "grey.png").string(), cv::Mat(4, 4, CV_8UC1, cv::Scalar(9)));
  cv::imwrite((dir / "rgb.png").string(), cv::Mat(4, 4, CV_8UC3, cv::Scalar(9)));
  const std::string m = ErrorOf([&] { ReadDepthImage(dir / "grey.png"); });
  EXPECT_THAT(m, HasSubstr("grey.png"));
  EXPECT_THAT(m, HasSubstr("expected 16-bit"));
  EXPECT_THAT(m, HasSubstr("8-bit"));
  EXPECT_THROW(ReadDepthImage(dir / "rgb.png"), IoError);
}

TEST(ImageIo, MissingTruncatedAndNonImageFilesAreIoErrors) {
  test::TempDir dir;
  EXPECT_THAT(ErrorOf([&] { ReadDepthImage(dir / "nope.png"); }), HasSubstr("no such file"));
  cv::Mat d(64, 64, CV_16UC1, cv::Scalar(1000));
  cv::randu(d, 0, 4000);
  WriteImage(dir / "full.png", d);
  const auto size = fs::file_size(dir / "full.png");
  fs::copy_file(dir / "full.png", dir / "cut.png");
  fs::resize_file(dir / "cut.png", size / 3);
  EXPECT_THROW(ReadDepthImage(dir / "cut.png"), IoError);
  std::ofstream(dir / "text.png") << "not a png";
  EXPECT_THAT(ErrorOf([&] { ReadDepthImage(dir / "text.png"); }), HasSubstr("cannot decode"));
  EXPECT_THROW(ReadDepthImage(dir.path()), IoError);
}

TEST(ImageIo, ColourIsAlwaysThreeChannelBgr) {
  test::TempDir dir;
  cv::imwrite((dir / "g.png").string(), cv::Mat(3, 5, CV_8UC1, cv::Scalar(77)));
  cv::imwrite((dir / "a.png").string(), cv::Mat(3, 5, CV_8UC4, cv::Scalar(1, 2, 3, 4)));
  cv::imwrite((dir / "deep.png").string(), cv::Mat(3, 5, CV_16UC3, cv::Scalar(1, 2, 3)));
  const cv::Mat g = ReadColorImage(dir / "g.png");
  EXPECT_EQ(g.type(), CV_8UC3);
  EXPECT_EQ(g.at<cv::Vec3b>(1, 1), cv::Vec3b(77, 77, 77));
  EXPECT_EQ(ReadColorImage(dir / "a.png").at<cv::Vec3b>(0, 0), cv::Vec3b(1, 2, 3));
  EXPECT_THAT(ErrorOf([&] { ReadColorImage(dir / "deep.png"); }), HasSubstr("expected 8-bit"));
}

TEST(ImageIo, FailedWritesLeaveNoFile) {
  test::TempDir dir;
  EXPECT_THAT(ErrorOf([&] { WriteImage(dir / "missing_folder" / "x.png", cv::Mat(2, 2, CV_8UC1)); }),
              HasSubstr("does not exist"));
  EXPECT_THROW(WriteImage(dir / "x.jpg", cv::Mat(2, 2, CV_16UC1)), InvalidArgument);
  EXPECT_THROW(WriteImage(dir / "x.unknownext", cv::Mat(2, 2, CV_8UC1, cv::Scalar(1))), IoError);
  EXPECT_THROW(WriteFileAtomically(dir / "y.txt",
                                   [](const fs::path& tmp) {
                                     std::ofstream(tmp) << "half";
                                     throw IoError("disk full");
                                   }),
               IoError);
  EXPECT_EQ(FilesIn(dir.path()), 0) << "neither the target nor a temporary file may remain";
}

TEST(ImageIo, ReadTextFileReportsMissingFiles) {
  test::TempDir dir;
  EXPECT_THROW(ReadTextFile(dir / "none.txt"), IoError);
  std::ofstream(dir / "t.txt") << "a\nb";
  EXPECT_EQ(ReadTextFile(dir / "t.txt"), "a\nb");
}

std::vector<uint8_t> Encode(const std::string& ext, const cv::Mat& image) {
  std::vector<uint8_t> bytes;
  EXPECT_TRUE(cv::imencode(ext, image, bytes)) << ext;
  return bytes;
}

void WriteBytes(const fs::path& path, const std::vector<uint8_t>& bytes) {
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()),
                                              static_cast<std::streamsize>(bytes.size()));
}

TEST(ImageIo, SniffReadsTheSizeOfEveryAcceptedFormat) {
  const cv::Mat colour(37, 53, CV_8UC3, cv::Scalar(10, 20, 30));
  const cv::Mat depth(37, 53, CV_16UC1, cv::Scalar(1234));
  for (const auto& [ext, format, image] : {std::tuple{".png", "PNG", depth}, {".jpg", "JPEG", colour},
                                          {".pgm", "PNM", depth}, {".ppm", "PNM", colour},
                                          {".tiff", "TIFF", depth}, {".bmp", "BMP", colour}}) {
    const std::vector<uint8_t> bytes = Encode(ext, image);
    const auto header = SniffImageHeader(bytes);
    ASSERT_TRUE(header) << ext;
    EXPECT_EQ(header->format, format) << ext;
    EXPECT_EQ(header->width, 53) << ext;
    EXPECT_EQ(header->height, 37) << ext;
    EXPECT_EQ(DecodeImage(bytes, "test").size(), cv::Size(53, 37)) << ext;
  }
  EXPECT_FALSE(SniffImageHeader(std::vector<uint8_t>{'G', 'I', 'F', '8', '9', 'a'}));
  EXPECT_FALSE(SniffImageHeader(std::vector<uint8_t>{}));
}

// Issue 10: a few bytes claiming a 100000 x 100000 image are refused before anything is allocated.
TEST(ImageIo, AbsurdHeaderSizesAreRefusedBeforeDecoding) {
  test::TempDir dir;
  std::vector<uint8_t> png = Encode(".png", cv::Mat(4, 4, CV_16UC1, cv::Scalar(7)));
  for (int k = 0; k < 2; ++k) {  // IHDR width and height, big-endian 100000
    png[16 + 4 * k] = 0x00, png[17 + 4 * k] = 0x01, png[18 + 4 * k] = 0x86, png[19 + 4 * k] = 0xA0;
  }
  WriteBytes(dir / "huge.png", png);
  const std::string m = ErrorOf([&] { ReadDepthImage(dir / "huge.png"); });
  EXPECT_THAT(m, HasSubstr("huge.png"));
  EXPECT_THAT(m, HasSubstr("100000x100000"));
  EXPECT_THAT(m, HasSubstr("over the limit"));

  const std::string pgm = "P5\n# a comment\n100000 100000\n65535\n";
  WriteBytes(dir / "huge.pgm", std::vector<uint8_t>(pgm.begin(), pgm.end()));
  EXPECT_THAT(ErrorOf([&] { ReadDepthImage(dir / "huge.pgm"); }), HasSubstr("over the limit"));

  std::vector<uint8_t> bmp = Encode(".bmp", cv::Mat(4, 4, CV_8UC3));
  bmp[18] = 0xFF, bmp[19] = 0xFF, bmp[20] = 0xFF, bmp[21] = 0x7F;  // width 2^31 - 1
  WriteBytes(dir / "wide.bmp", bmp);
  EXPECT_THAT(ErrorOf([&] { ReadColorImage(dir / "wide.bmp"); }), HasSubstr("over the limit"));

  std::vector<uint8_t> zero = Encode(".png", cv::Mat(4, 4, CV_8UC3));
  std::fill(zero.begin() + 16, zero.begin() + 20, 0);
  WriteBytes(dir / "zero.png", zero);
  EXPECT_THAT(ErrorOf([&] { ReadColorImage(dir / "zero.png"); }), HasSubstr("empty size"));

  const std::string gif = "GIF89a\x01\x00\x01\x00";
  WriteBytes(dir / "x.gif", std::vector<uint8_t>(gif.begin(), gif.end()));
  EXPECT_THAT(ErrorOf([&] { ReadColorImage(dir / "x.gif"); }), HasSubstr("not PNG, JPEG, PNM, TIFF or BMP"));
}

TEST(ImageIo, FilesOverTheSizeLimitAreRefusedUnread) {
  test::TempDir dir;
  {
    std::ofstream(dir / "big.txt") << "x";
  }
  fs::resize_file(dir / "big.txt", static_cast<uintmax_t>(kMaxTextFileBytes) + 1);  // sparse: no disk used
  const std::string m = ErrorOf([&] { ReadTextFile(dir / "big.txt"); });
  EXPECT_THAT(m, HasSubstr("big.txt"));
  EXPECT_THAT(m, HasSubstr("more than the"));
  EXPECT_THAT(ErrorOf([&] { ReadFileBytes(dir / "big.txt", 10, "list"); }), HasSubstr("list "));
  EXPECT_EQ(ReadFileBytes("/proc/self/stat", 1 << 20, "proc").empty(), false) << "files of unknown size";
}

}  // namespace
}  // namespace rgbdhand
