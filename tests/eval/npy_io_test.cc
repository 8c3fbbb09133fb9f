#include "eval/npy_io.h"

#include <gtest/gtest.h>

#include <fstream>
#include <stdexcept>

#include "tests/eval/eval_test_util.h"
#include "tests/file_bytes.h"

namespace flowclas::eval {
namespace {

using ::flowclas::testing::ReadBytes;

TEST(NpyIo, RoundTripAndNumpyHeader) {
  const std::string dir = testing::FreshDir("npy");
  cv::Mat map(3, 5, CV_32FC1);
  for (int i = 0; i < 15; ++i) map.at<float>(i / 5, i % 5) = 0.1f * i - 0.7f;
  WriteNpy(dir + "/m.npy", map);
  const std::string bytes = ReadBytes(dir + "/m.npy");
  ASSERT_GE(bytes.size(), 10u);
  EXPECT_EQ(bytes.substr(0, 6), "\x93NUMPY");
  EXPECT_EQ(bytes[6], '\x01');
  const size_t header_len =
      static_cast<unsigned char>(bytes[8]) | (static_cast<unsigned char>(bytes[9]) << 8);
  EXPECT_EQ((10 + header_len) % 64, 0u);  // data aligned as NumPy writes it
  const std::string header = bytes.substr(10, header_len);
  EXPECT_NE(header.find("'descr': '<f4'"), std::string::npos) << header;
  EXPECT_NE(header.find("'fortran_order': False"), std::string::npos);
  EXPECT_NE(header.find("'shape': (3, 5)"), std::string::npos);
  EXPECT_EQ(header.back(), '\n');
  EXPECT_EQ(bytes.size(), 10 + header_len + 15 * 4);
  const cv::Mat back = ReadNpy(dir + "/m.npy");
  EXPECT_EQ(cv::norm(back, map, cv::NORM_INF), 0.0);  // a round trip copies the float bits
}

// A minimal .npy written by hand, as NumPy would for np.float64 of shape (2,).
TEST(NpyIo, ReadsFloat64AndOneDimensional) {
  const std::string dir = testing::FreshDir("npy");
  std::string header = "{'descr': '<f8', 'fortran_order': False, 'shape': (2,), }";
  header.append(128 - 10 - header.size() - 1, ' ');
  header += '\n';
  std::string bytes = std::string("\x93NUMPY\x01\x00", 8);
  bytes += static_cast<char>(header.size());
  bytes += '\0';
  bytes += header;
  const double v[2] = {0.25, -3.5};
  bytes.append(reinterpret_cast<const char*>(v), sizeof(v));
  std::ofstream(dir + "/v.npy", std::ios::binary) << bytes;
  const cv::Mat m = ReadNpy(dir + "/v.npy");
  ASSERT_EQ(m.size(), cv::Size(2, 1));
  EXPECT_EQ(m.at<float>(0, 0), 0.25f);  // dyadic: exact in float
  EXPECT_EQ(m.at<float>(0, 1), -3.5f);
}

TEST(NpyIo, BadFilesNameThePath) {
  const std::string dir = testing::FreshDir("npy");
  std::ofstream(dir + "/junk.npy") << "hello";
  try {
    ReadNpy(dir + "/junk.npy");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("junk.npy: not a .npy file"), std::string::npos);
  }
  // Truncated data.
  WriteNpy(dir + "/t.npy", cv::Mat(4, 4, CV_32FC1, cv::Scalar(1)));
  const std::string bytes = ReadBytes(dir + "/t.npy");
  std::ofstream(dir + "/t.npy", std::ios::binary | std::ios::trunc)
      << bytes.substr(0, bytes.size() - 4);
  try {
    ReadNpy(dir + "/t.npy");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ReadNpy(dir + "/absent.npy"), std::runtime_error);
  EXPECT_THROW(WriteNpy(dir + "/x.npy", cv::Mat(2, 2, CV_64FC1)), std::runtime_error);
}

// A .npy header with the given shape text, '<f4', and `data` bytes after it.
std::string NpyWithShape(const std::string& shape, size_t data) {
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': " + shape + ", }";
  header.append(63 - (10 + header.size()) % 64, ' ');
  header.push_back('\n');
  std::string b = "\x93NUMPY";
  b.push_back('\x01');
  b.push_back('\x00');
  b.push_back(static_cast<char>(header.size() & 0xff));
  b.push_back(static_cast<char>(header.size() >> 8));
  return b + header + std::string(data, '\0');
}

void ExpectNpyError(const std::string& bytes, const std::string& what) {
  try {
    ParseNpy(bytes, "bad.npy");
    FAIL() << "parsed";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.npy"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}

// Fuzz findings of tests/fuzz/npy_fuzz.cc (regression inputs in tests/fuzz/corpus/npy/ too).
TEST(NpyIo, HugeDimensionsAreErrorsNotOtherExceptions) {
  // std::stoll threw std::out_of_range on a 30-digit dimension.
  ExpectNpyError(NpyWithShape("(777777777777777777777777777771, 1)", 4), "too large");
  // (2^31 - 1)^2 * 8 bytes overflowed size_t arithmetic before the size check.
  ExpectNpyError(NpyWithShape("(2147483647, 2147483647)", 4), "too large");
  ExpectNpyError(NpyWithShape("(3000000000,)", 4), "too large");
  ExpectNpyError(NpyWithShape("(0, 5)", 0), "empty");
  EXPECT_EQ(ParseNpy(NpyWithShape("(2, 3)", 24), "ok.npy").size(), cv::Size(3, 2));
  EXPECT_EQ(ParseNpy(NpyWithShape("(1, 2, 3)", 24), "ok.npy").size(), cv::Size(3, 2));
}

}  // namespace
}  // namespace flowclas::eval
