#include "eval/hdf5_io.h"

#include <gtest/gtest.h>

#include <hdf5.h>

#include <chrono>
#include <thread>
#include <vector>

#include "tests/eval/eval_test_util.h"
#include "tests/file_bytes.h"

namespace flowclas::eval {
namespace {

TEST(Hdf5Io, WritesGzipFloat16ValueReadableByTheCApi) {
  const std::string dir = testing::FreshDir("h5");
  const std::string path = dir + "/sub/frame.hdf5";
  cv::Mat map(7, 9, CV_32FC1);
  for (int i = 0; i < 63; ++i) map.at<float>(i / 9, i % 9) = 0.01f * i + 1.0f / 3;
  WriteHdf5Float16(path, map);

  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  const hid_t dataset = H5Dopen2(file, "value", H5P_DEFAULT);
  ASSERT_GE(dataset, 0);
  // Stored type: a 2-byte IEEE float (what h5py maps to numpy float16).
  const hid_t type = H5Dget_type(dataset);
  EXPECT_EQ(H5Tget_class(type), H5T_FLOAT);
  EXPECT_EQ(H5Tget_size(type), 2u);
  size_t spos, epos, esize, mpos, msize;
  H5Tget_fields(type, &spos, &epos, &esize, &mpos, &msize);
  EXPECT_EQ(spos, 15u);
  EXPECT_EQ(esize, 5u);
  EXPECT_EQ(msize, 10u);
  EXPECT_EQ(H5Tget_ebias(type), 15u);
  // Shape and the gzip filter.
  const hid_t space = H5Dget_space(dataset);
  hsize_t dims[2] = {0, 0};
  ASSERT_EQ(H5Sget_simple_extent_ndims(space), 2);
  H5Sget_simple_extent_dims(space, dims, nullptr);
  EXPECT_EQ(dims[0], 7u);
  EXPECT_EQ(dims[1], 9u);
  const hid_t plist = H5Dget_create_plist(dataset);
  bool gzip = false;
  for (int i = 0; i < H5Pget_nfilters(plist); ++i) {
    unsigned flags = 0;
    size_t n = 0;
    gzip |=
        H5Pget_filter2(plist, i, &flags, &n, nullptr, 0, nullptr, nullptr) == H5Z_FILTER_DEFLATE;
  }
  EXPECT_TRUE(gzip);
  // Values, converted by HDF5 to float: the float16 rounding of the input.
  std::vector<float> values(63);
  ASSERT_GE(H5Dread(dataset, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), 0);
  cv::Mat half;
  map.convertTo(half, CV_16F);
  cv::Mat rounded;
  half.convertTo(rounded, CV_32F);
  // Bit equality: the writer rounds with the same cv::Mat::convertTo(CV_16F) (round to nearest
  // even, with F16C or without), and HDF5's widening of a float16 to float is exact.
  for (int i = 0; i < 63; ++i) {
    EXPECT_EQ(values[i], rounded.at<float>(i / 9, i % 9)) << i;
    EXPECT_NEAR(values[i], map.at<float>(i / 9, i % 9), 1e-3);
  }
  H5Pclose(plist);
  H5Sclose(space);
  H5Tclose(type);
  H5Dclose(dataset);
  H5Fclose(file);
}

TEST(Hdf5Io, TheSameScoresGiveTheSameBytesWheneverWritten) {
  const std::string dir = testing::FreshDir("h5_same");
  cv::Mat map(5, 6, CV_32FC1, cv::Scalar(0.25));
  WriteHdf5Float16(dir + "/a.hdf5", map);
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));  // HDF5 timestamps are seconds
  WriteHdf5Float16(dir + "/b.hdf5", map);
  EXPECT_EQ(::flowclas::testing::ReadBytes(dir + "/a.hdf5"),
            ::flowclas::testing::ReadBytes(dir + "/b.hdf5"));
}

TEST(Hdf5Io, RejectsNonFloatMaps) {
  const std::string dir = testing::FreshDir("h5");
  EXPECT_THROW(WriteHdf5Float16(dir + "/x.hdf5", cv::Mat(2, 2, CV_8UC1)), std::runtime_error);
}

}  // namespace
}  // namespace flowclas::eval
