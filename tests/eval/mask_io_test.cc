#include "eval/mask_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <stdexcept>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "tests/eval/eval_test_util.h"

namespace flowclas::eval {
namespace {

namespace fs = std::filesystem;

void WriteText(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

cv::Mat Block(int x0, int x1) {
  cv::Mat m(4, 6, CV_8UC1, cv::Scalar(0));
  m.colRange(x0, x1).setTo(255);
  return m;
}

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(MaskIo, FolderWithJsonIous) {
  const std::string dir = testing::FreshDir("masks");
  cv::imwrite(dir + "/000.png", Block(0, 2));
  cv::imwrite(dir + "/001.png", Block(2, 6));
  WriteText(dir + "/masks.json", R"({"masks": [{"file": "000.png", "predicted_iou": 0.8},
                                               {"file": "001.png", "predicted_iou": 0.95}]})");
  const std::vector<ScoreMask> masks = ReadMaskFolder(dir);
  ASSERT_EQ(masks.size(), 2u);
  // Decimal text parsed to the nearest double, as the literal is: the same value.
  EXPECT_DOUBLE_EQ(masks[0].predicted_iou, 0.8);
  EXPECT_DOUBLE_EQ(masks[1].predicted_iou, 0.95);
  EXPECT_EQ(cv::countNonZero(masks[0].mask), 8);
  EXPECT_EQ(cv::countNonZero(masks[1].mask), 16);
  EXPECT_NE(masks[1].source.find("001.png"), std::string::npos);
}

TEST(MaskIo, FolderWithCsvAndWithoutMetadata) {
  const std::string dir = testing::FreshDir("masks");
  cv::imwrite(dir + "/a.png", Block(0, 3));
  cv::imwrite(dir + "/b.png", Block(3, 6));
  const std::vector<ScoreMask> plain = ReadMasks(dir);
  ASSERT_EQ(plain.size(), 2u);
  EXPECT_DOUBLE_EQ(plain[0].predicted_iou, 1.0);
  WriteText(dir + "/masks.csv", "file,predicted_iou\na.png,0.5\nb.png,0.75\n");
  const std::vector<ScoreMask> csv = ReadMaskFolder(dir);
  EXPECT_DOUBLE_EQ(csv[0].predicted_iou, 0.5);  // parsed text, as the literal: the same double
  EXPECT_DOUBLE_EQ(csv[1].predicted_iou, 0.75);
  WriteText(dir + "/masks.csv", "file,predicted_iou\na.png,high\n");
  EXPECT_NE(ErrorOf([&] { ReadMaskFolder(dir); }).find("line 2"), std::string::npos);
}

TEST(MaskIo, MetadataMustCoverEveryMask) {
  const std::string dir = testing::FreshDir("masks");
  cv::imwrite(dir + "/000.png", Block(0, 2));
  cv::imwrite(dir + "/001.png", Block(2, 6));
  WriteText(dir + "/masks.json", R"({"masks": [{"file": "000.png", "predicted_iou": 0.8}]})");
  EXPECT_NE(ErrorOf([&] { ReadMaskFolder(dir); }).find("does not list mask 001.png"),
            std::string::npos);
  WriteText(dir + "/masks.json", R"({"masks": [{"file": "000.png", "predicted_iou": 0.8},
      {"file": "001.png", "predicted_iou": 0.7}, {"file": "002.png", "predicted_iou": 0.7}]})");
  EXPECT_NE(ErrorOf([&] { ReadMaskFolder(dir); }).find("002.png: listed in"), std::string::npos);
}

TEST(MaskIo, UnreadableMaskFileNamesIt) {
  const std::string dir = testing::FreshDir("masks");
  WriteText(dir + "/000.png", "not a png");
  const std::string msg = ErrorOf([&] { ReadMaskFolder(dir); });
  EXPECT_NE(msg.find("000.png"), std::string::npos) << msg;
  EXPECT_NE(msg.find("not a PNG, JPEG, WebP or BMP"), std::string::npos) << msg;
  EXPECT_NE(ErrorOf([&] { ReadMasks(dir + "/missing"); }).find("does not exist"),
            std::string::npos);
}

// A mask is outside bytes like any image: a PNG header claiming 60000 x 60000 pixels is refused
// from its header, before the decoder allocates 3.6 GB.
TEST(MaskIo, DeclaredSizeAboveThePixelLimitRefusedBeforeDecoding) {
  const std::string dir = testing::FreshDir("masks");
  std::vector<unsigned char> png;
  cv::imencode(".png", Block(0, 2), png);
  for (int at : {16, 20}) {  // IHDR width and height, big-endian
    png[at] = 0x00, png[at + 1] = 0x00, png[at + 2] = 0xEA, png[at + 3] = 0x60;
  }
  std::ofstream(dir + "/000.png", std::ios::binary)
      .write(reinterpret_cast<const char*>(png.data()), png.size());
  const std::string msg = ErrorOf([&] { ReadMaskFolder(dir); });
  EXPECT_NE(msg.find("000.png: PNG declares 60000x60000 pixels, more than the limit"),
            std::string::npos)
      << msg;
}

TEST(MaskIo, MasksOfDifferentSizesRejected) {
  const std::string dir = testing::FreshDir("masks");
  cv::imwrite(dir + "/000.png", Block(0, 2));
  cv::imwrite(dir + "/001.png", cv::Mat(5, 6, CV_8UC1, cv::Scalar(255)));
  EXPECT_NE(ErrorOf([&] { ReadMaskFolder(dir); }).find("001.png: mask is 6x5"), std::string::npos);
}

TEST(MaskIo, InstanceMapWithIous) {
  const std::string dir = testing::FreshDir("masks");
  cv::Mat ids(4, 6, CV_16UC1, cv::Scalar(0));
  ids.colRange(0, 2).setTo(3);
  ids.colRange(4, 6).setTo(300);  // 16-bit ids
  cv::imwrite(dir + "/frame.png", ids);
  std::vector<ScoreMask> masks = ReadInstanceMap(dir + "/frame.png");
  ASSERT_EQ(masks.size(), 2u);
  EXPECT_DOUBLE_EQ(masks[0].predicted_iou, 1.0);
  EXPECT_EQ(cv::countNonZero(masks[1].mask), 8);
  WriteText(dir + "/frame.json", R"({"instances": [{"id": 3, "predicted_iou": 0.6},
                                                   {"id": 300, "predicted_iou": 0.9}]})");
  masks = ReadMasks(dir + "/frame.png");
  EXPECT_DOUBLE_EQ(masks[0].predicted_iou, 0.6);  // parsed text, as the literal: the same double
  EXPECT_DOUBLE_EQ(masks[1].predicted_iou, 0.9);
  WriteText(dir + "/frame.json", R"({"instances": [{"id": 3, "predicted_iou": 0.6}]})");
  EXPECT_NE(ErrorOf([&] { ReadInstanceMap(dir + "/frame.png"); }).find("instance id 300"),
            std::string::npos);
}

}  // namespace
}  // namespace flowclas::eval
