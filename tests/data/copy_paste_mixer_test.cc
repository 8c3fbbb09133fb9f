#include "data/copy_paste_mixer.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <set>

#include "data/label_lut.h"
#include "data/rng.h"

namespace flowclas::data {
namespace {

// An inlier whose pixels encode their own position: (x % 256, y % 256, x / 256 + 16 * (y / 256)),
// with labels (x + y) % 19 and a void band.
Sample PositionScene(int h, int w) {
  Sample s;
  s.image = cv::Mat(h, w, CV_8UC3);
  s.labels = cv::Mat(h, w, CV_8UC1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      s.image.at<cv::Vec3b>(y, x) = cv::Vec3b(x % 256, y % 256, x / 256 + 16 * (y / 256));
      s.labels.at<uint8_t>(y, x) = (y < 10) ? kVoidLabel : static_cast<uint8_t>((x + y) % 19);
    }
  s.name = "scene";
  return s;
}

// A textured outlier: an ellipse (254) with 255 speckles, on a 0 background.
OutlierSample TexturedOutlier(int h, int w) {
  OutlierSample o;
  o.image = cv::Mat(h, w, CV_8UC3);
  cv::randu(o.image, cv::Scalar::all(0), cv::Scalar::all(256));
  o.mask = cv::Mat::zeros(h, w, CV_8UC1);
  cv::ellipse(o.mask, {w / 2, h / 2}, {w / 3, h / 4}, 20, 0, 360, cv::Scalar(kOutlierLabel),
              cv::FILLED);
  cv::rectangle(o.mask, {2, 2, 6, 6}, cv::Scalar(kVoidLabel), cv::FILLED);
  o.name = "outlier";
  return o;
}

// Checks every pixel of a mix against an independent reconstruction from the trace.
void CheckMix(const Sample& in, const OutlierSample& out, const CopyPasteOptions& opt,
              const MixResult& r) {
  const int H = opt.height, W = opt.width;
  ASSERT_EQ(r.mix_image.size(), cv::Size(W, H));
  ASSERT_EQ(r.mix_labels.size(), cv::Size(W, H));
  ASSERT_EQ(r.out_image.size(), cv::Size(W, H));
  const MixTrace& t = r.trace;
  // Reconstruct the scaled canvas the same documented way.
  cv::Mat src_mask = out.mask.clone();
  if (opt.ignore_outlier_background) src_mask.setTo(kVoidLabel, src_mask != kOutlierLabel);
  cv::Mat canvas, canvas_mask;
  ScalePadCrop(out.image, src_mask, t.scale, H, W, &canvas, &canvas_mask);
  EXPECT_EQ(t.object_box, TightBox(canvas_mask, kOutlierLabel));
  int pasted = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const int cy = y - t.paste_origin.y + t.object_box.y, cx = x - t.paste_origin.x + t.object_box.x;
      const bool in_box = !t.object_box.empty() && y >= t.paste_origin.y &&
                          y < t.paste_origin.y + t.object_box.height && x >= t.paste_origin.x &&
                          x < t.paste_origin.x + t.object_box.width;
      const bool object = in_box && canvas_mask.at<uint8_t>(cy, cx) == kOutlierLabel;
      const uint8_t label = r.mix_labels.at<uint8_t>(y, x);
      if (object) {
        ++pasted;
        ASSERT_EQ(label, kOutlierLabel) << x << "," << y;
        ASSERT_EQ(r.mix_image.at<cv::Vec3b>(y, x), canvas.at<cv::Vec3b>(cy, cx)) << x << "," << y;
      } else {
        // The inlier pixel the crop (after flips) put here, and its label, unchanged.
        int sx = x + t.crop_origin.x, sy = y + t.crop_origin.y;
        if (t.hflip) sx = in.image.cols - 1 - sx;
        if (t.vflip) sy = in.image.rows - 1 - sy;
        ASSERT_NE(label, kOutlierLabel) << x << "," << y;
        ASSERT_EQ(label, in.labels.at<uint8_t>(sy, sx)) << x << "," << y;
        ASSERT_EQ(r.mix_image.at<cv::Vec3b>(y, x), in.image.at<cv::Vec3b>(sy, sx)) << x << "," << y;
      }
    }
  EXPECT_EQ(pasted, cv::countNonZero(canvas_mask == kOutlierLabel)) << "the whole object fits";
  // x_out: unscaled, centre-placed; labels 254 / 0 / 255 only, image 0 on padding.
  cv::Mat xo, yo;
  PadAndCenterCrop(out.image, src_mask, H, W, &xo, &yo);
  EXPECT_EQ(cv::countNonZero(r.out_labels != yo), 0);
  if (!t.gray_out) {
    cv::Mat diff;
    cv::absdiff(r.out_image, xo, diff);
    EXPECT_EQ(cv::countNonZero(diff.reshape(1)), 0);
  }
  std::set<int> values;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) values.insert(r.out_labels.at<uint8_t>(y, x));
  for (int v : values) EXPECT_TRUE(v == 0 || v == kOutlierLabel || v == kVoidLabel) << v;
}

TEST(CopyPasteMixer, LabelsAndPixelsAgreeExactly) {
  CopyPasteOptions opt;
  opt.height = 96;
  opt.width = 160;
  const Sample in = PositionScene(120, 300);
  const OutlierSample out = TexturedOutlier(90, 130);
  CopyPasteMixer mixer(opt);
  std::set<double> scales;
  int flips = 0;
  for (uint64_t k = 0; k < 40; ++k) {
    std::mt19937_64 rng(SampleSeed(11, k));
    const MixResult r = mixer.Mix(in, out, rng);
    CheckMix(in, out, opt, r);
    scales.insert(r.trace.scale);
    flips += r.trace.hflip;
  }
  EXPECT_EQ(scales, (std::set<double>{0.1, 0.125, 0.25, 0.5, 0.75}));
  EXPECT_GT(flips, 5);
  EXPECT_LT(flips, 35);
}

TEST(CopyPasteMixer, PastedPixelsOverwriteVoidAndPaddingAndSmallScenesArePadded) {
  CopyPasteOptions opt;
  opt.height = 64;
  opt.width = 64;
  opt.scale_factors = {1.0};
  Sample in = PositionScene(40, 50);  // smaller than the crop: padded with 255
  in.labels.setTo(kVoidLabel);
  OutlierSample out = TexturedOutlier(60, 60);
  CopyPasteMixer mixer(opt);
  std::mt19937_64 rng(5);
  const MixResult r = mixer.Mix(in, out, rng);
  EXPECT_EQ(cv::countNonZero(r.mix_labels == kOutlierLabel),
            cv::countNonZero(out.mask == kOutlierLabel));
  EXPECT_EQ(cv::countNonZero(r.mix_labels == kVoidLabel) +
                cv::countNonZero(r.mix_labels == kOutlierLabel),
            64 * 64);
}

TEST(CopyPasteMixer, SeededAndReproducible) {
  CopyPasteOptions opt;
  opt.height = 64;
  opt.width = 96;
  const Sample in = PositionScene(100, 200);
  const OutlierSample out = TexturedOutlier(80, 80);
  CopyPasteMixer mixer(opt);
  std::mt19937_64 a(42), b(42), c(43);
  const MixResult ra = mixer.Mix(in, out, a), rb = mixer.Mix(in, out, b), rc = mixer.Mix(in, out, c);
  EXPECT_EQ(cv::countNonZero(ra.mix_labels != rb.mix_labels), 0);
  EXPECT_EQ(cv::countNonZero(cv::Mat(ra.mix_image != rb.mix_image).reshape(1)), 0);
  const bool same = ra.trace.crop_origin == rc.trace.crop_origin &&
                    ra.trace.paste_origin == rc.trace.paste_origin && ra.trace.scale == rc.trace.scale;
  EXPECT_FALSE(same);
}

TEST(CopyPasteMixer, AlloOptions) {
  CopyPasteOptions opt = CopyPasteOptions::Allo();
  EXPECT_EQ(opt.height, 540);
  EXPECT_EQ(opt.width, 960);
  opt.height = 80;
  opt.width = 120;
  opt.continuous_scale = true;
  opt.min_scale = 0.3;
  opt.max_scale = 0.6;
  const Sample in = PositionScene(100, 200);
  const OutlierSample out = TexturedOutlier(90, 100);
  CopyPasteMixer mixer(opt);
  int gray = 0, vflips = 0;
  for (uint64_t k = 0; k < 30; ++k) {
    std::mt19937_64 rng(SampleSeed(3, k));
    const MixResult r = mixer.Mix(in, out, rng);
    CheckMix(in, out, opt, r);
    EXPECT_GE(r.trace.scale, 0.3);
    EXPECT_LT(r.trace.scale, 0.6);
    EXPECT_EQ(cv::countNonZero(r.out_labels == 0), 0) << "ALLO ignores COCO backgrounds";
    if (r.trace.gray_out) {
      ++gray;
      std::vector<cv::Mat> ch;
      cv::split(r.out_image, ch);
      EXPECT_EQ(cv::countNonZero(ch[0] != ch[1]), 0);
    }
    vflips += r.trace.vflip;
  }
  EXPECT_GT(gray, 3);
  EXPECT_LT(gray, 27);
  EXPECT_GT(vflips, 3);
}

TEST(CopyPasteMixer, BadInputsAreRejected) {
  CopyPasteOptions opt;
  opt.scale_factors.clear();
  EXPECT_THROW(CopyPasteMixer{opt}, std::invalid_argument);
  CopyPasteMixer mixer(CopyPasteOptions{});
  Sample in = PositionScene(10, 10);
  in.labels = cv::Mat(9, 10, CV_8UC1);
  std::mt19937_64 rng(1);
  EXPECT_THROW(mixer.Mix(in, TexturedOutlier(10, 10), rng), std::invalid_argument);
}

}  // namespace
}  // namespace flowclas::data
