#include "data/image_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tests/temp_path.h"
#include "tests/test_data.h"

namespace flowclas::data {
namespace {

namespace fs = std::filesystem;

std::string TempDir(const std::string& name) {
  const fs::path d = fs::path(::flowclas::testing::UniqueTempPath("image_io_" + name));
  fs::create_directories(d);
  return d.string();
}

void WriteBytes(const std::string& path, const std::vector<unsigned char>& b) {
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(b.data()), b.size());
}

cv::Mat TestImage() {
  cv::Mat m(24, 40, CV_8UC3);
  for (int r = 0; r < m.rows; ++r)
    for (int c = 0; c < m.cols; ++c) m.at<cv::Vec3b>(r, c) = cv::Vec3b(c * 6, r * 10, 200);
  return m;  // RGB: R grows with x, G with y
}

std::vector<unsigned char> Encode(const cv::Mat& rgb, const std::string& ext) {
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  std::vector<unsigned char> b;
  std::vector<int> params;
  if (ext == ".webp") params = {cv::IMWRITE_WEBP_QUALITY, 101};  // lossless
  cv::imencode(ext, bgr, b, params);
  return b;
}

TEST(ImageIo, DecodesByContentNotName) {
  const std::string dir = TempDir("content");
  for (const std::string ext : {".png", ".jpg", ".webp"}) {
    const std::string path = dir + "/misnamed" + ext + ".png";  // always named .png
    WriteBytes(path, Encode(TestImage(), ext));
    const cv::Mat m = ReadImage(path);
    ASSERT_EQ(m.type(), CV_8UC3) << ext;
    ASSERT_EQ(m.size(), cv::Size(40, 24)) << ext;
    // RGB order preserved (JPEG is lossy: allow a small error).
    const cv::Vec3b px = m.at<cv::Vec3b>(10, 30);
    EXPECT_NEAR(px[0], 180, ext == ".jpg" ? 12 : 0) << ext;
    EXPECT_NEAR(px[1], 100, ext == ".jpg" ? 12 : 0) << ext;
    EXPECT_NEAR(px[2], 200, ext == ".jpg" ? 12 : 0) << ext;
  }
  EXPECT_EQ(SniffFormat(Encode(TestImage(), ".jpg")), ImageFormat::kJpeg);
  EXPECT_EQ(SniffFormat(Encode(TestImage(), ".webp")), ImageFormat::kWebp);
  EXPECT_EQ(SniffFormat(Encode(TestImage(), ".png")), ImageFormat::kPng);
}

TEST(ImageIo, MissingTruncatedAndGarbageFilesNameTheFile) {
  const std::string dir = TempDir("bad");
  try {
    ReadImage(dir + "/nope.png");
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("nope.png"), std::string::npos) << e.what();
  }
  for (const std::string ext : {".png", ".jpg", ".webp"}) {
    std::vector<unsigned char> b = Encode(TestImage(), ext);
    b.resize(b.size() * 2 / 3);
    const std::string path = dir + "/cut" + ext;
    WriteBytes(path, b);
    try {
      ReadImage(path);
      FAIL() << "truncated " << ext << " decoded";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    }
  }
  WriteBytes(dir + "/garbage.png", {'h', 'e', 'l', 'l', 'o', 0, 1, 2, 3});
  EXPECT_THROW(ReadImage(dir + "/garbage.png"), std::runtime_error);
  WriteBytes(dir + "/empty.png", {});
  EXPECT_THROW(ReadImage(dir + "/empty.png"), std::runtime_error);
}

TEST(ImageIo, LabelsAreSingleChannelAndColourMapsAreRejected) {
  const std::string dir = TempDir("labels");
  cv::Mat y(8, 12, CV_8UC1, cv::Scalar(3));
  y.at<uint8_t>(2, 5) = 255;
  cv::imwrite(dir + "/y.png", y);
  const cv::Mat back = ReadLabel(dir + "/y.png");
  ASSERT_EQ(back.type(), CV_8UC1);
  EXPECT_EQ(cv::countNonZero(back != y), 0);
  // A gray map stored as 3 equal channels is accepted.
  cv::Mat y3;
  cv::cvtColor(y, y3, cv::COLOR_GRAY2BGR);
  cv::imwrite(dir + "/y3.png", y3);
  EXPECT_EQ(cv::countNonZero(ReadLabel(dir + "/y3.png") != y), 0);
  // A colour-coded one is not.
  y3.at<cv::Vec3b>(0, 0) = cv::Vec3b(1, 2, 3);
  cv::imwrite(dir + "/colour.png", y3);
  EXPECT_THROW(ReadLabel(dir + "/colour.png"), std::runtime_error);
  cv::Mat y16(4, 4, CV_16UC1, cv::Scalar(300));
  cv::imwrite(dir + "/y16.png", y16);
  EXPECT_THROW(ReadLabel(dir + "/y16.png"), std::runtime_error);
}

TEST(ImageIo, DeclaredSizeIsReadFromEveryHeader) {
  cv::Mat gray(24, 40, CV_8UC1, cv::Scalar(7));
  for (const std::string ext : {".png", ".jpg", ".webp", ".bmp"}) {
    const std::vector<unsigned char> b = Encode(TestImage(), ext);
    EXPECT_EQ(DeclaredSize(b, SniffFormat(b)), cv::Size(40, 24)) << ext;
    EXPECT_EQ(DecodeImage(b, "x" + ext).size(), cv::Size(40, 24)) << ext;
  }
  for (int q : {80, 101}) {  // lossy VP8 and lossless VP8L
    std::vector<unsigned char> b;
    cv::imencode(".webp", gray, b, {cv::IMWRITE_WEBP_QUALITY, q});
    EXPECT_EQ(DeclaredSize(b, ImageFormat::kWebp), cv::Size(40, 24)) << q;
  }
  std::vector<unsigned char> p;
  cv::imencode(".jpg", gray, p, {cv::IMWRITE_JPEG_PROGRESSIVE, 1});
  EXPECT_EQ(DeclaredSize(p, ImageFormat::kJpeg), cv::Size(40, 24));
  EXPECT_EQ(DeclaredSize({0xFF, 0xD8, 0xFF}, ImageFormat::kJpeg), cv::Size(-1, -1));
}

// A 40 x 24 PNG whose IHDR is rewritten to claim `width` x `height` (CRC left stale: the size
// check comes first).
std::vector<unsigned char> PngClaiming(uint32_t width, uint32_t height) {
  std::vector<unsigned char> b = Encode(TestImage(), ".png");
  for (int i = 0; i < 4; ++i) {
    b[16 + i] = static_cast<unsigned char>(width >> (24 - 8 * i));
    b[20 + i] = static_cast<unsigned char>(height >> (24 - 8 * i));
  }
  return b;
}

TEST(ImageIo, DeclaredSizesAboveTheLimitAreRefusedBeforeDecoding) {
  EXPECT_EQ(MaxImagePixels(), kDefaultMaxImagePixels);
  try {
    DecodeImage(PngClaiming(60000, 60000), "huge.png");
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("huge.png"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("60000x60000"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("limit"), std::string::npos) << e.what();
  }
  EXPECT_THROW(DecodeLabel(PngClaiming(0xFFFFFFFFu, 2), "wide.png"), std::runtime_error);
  EXPECT_THROW(DecodeImage(PngClaiming(0, 5), "zero.png"), std::runtime_error);
  // A 32 x 32 JPEG passes a 1024-pixel limit, fails a 1023-pixel one.
  const std::vector<unsigned char> jpg = Encode(cv::Mat(32, 32, CV_8UC3, cv::Scalar(1, 2, 3)),
                                                ".jpg");
  SetMaxImagePixels(1024);
  EXPECT_NO_THROW(DecodeImage(jpg, "ok.jpg"));
  SetMaxImagePixels(1023);
  EXPECT_THROW(DecodeImage(jpg, "big.jpg"), std::runtime_error);
  SetMaxImagePixels(kDefaultMaxImagePixels);
  EXPECT_THROW(SetMaxImagePixels(0), std::invalid_argument);
}

TEST(ImageIo, FormatsOutsideTheListAreRefused) {
  std::vector<unsigned char> tiff;
  cv::imencode(".tiff", cv::Mat(4, 4, CV_8UC3, cv::Scalar(9)), tiff);
  try {
    DecodeImage(tiff, "scan.png");
    FAIL() << "TIFF decoded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("scan.png: not a PNG, JPEG, WebP or BMP"),
              std::string::npos)
        << e.what();
  }
}

TEST(ImageIo, SizeMismatchNamesTheLabelFile) {
  try {
    CheckSameSize(cv::Mat(10, 20, CV_8UC3), cv::Mat(10, 21, CV_8UC1), "lab.png");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("lab.png"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("21x10"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(CheckSameSize(cv::Mat(10, 20, CV_8UC3), cv::Mat(10, 20, CV_8UC1), "x"));
}

TEST(ImageIo, ReadsRealSmiycJpegNamedPngAndWebp) {
  REQUIRE_SHARED_DATA(ra, "smiyc_ra21_val");
  REQUIRE_SHARED_DATA(ro, "smiyc_ro21_val");
  const auto bytes = ReadFileBytes(ra + "/images/0.png");
  EXPECT_EQ(SniffFormat(bytes), ImageFormat::kJpeg);
  EXPECT_EQ(ReadImage(ra + "/images/0.png").size(), cv::Size(1280, 720));
  EXPECT_EQ(SniffFormat(ReadFileBytes(ro + "/images/0.webp")), ImageFormat::kWebp);
  EXPECT_EQ(ReadImage(ro + "/images/0.webp").size(), cv::Size(1920, 1080));
}

}  // namespace
}  // namespace flowclas::data
