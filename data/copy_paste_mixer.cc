#include "data/copy_paste_mixer.h"

#include <algorithm>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "data/label_lut.h"
#include "data/rng.h"

namespace flowclas::data {

CopyPasteOptions CopyPasteOptions::Allo() {
  CopyPasteOptions o;
  o.height = 540;
  o.width = 960;
  o.vflip_probability = 0.5;
  o.ignore_outlier_background = true;
  o.gray_outlier_probability = 0.5;
  return o;
}

void PadAndCenterCrop(const cv::Mat& image, const cv::Mat& mask, int height, int width,
                      cv::Mat* image_out, cv::Mat* mask_out, uint8_t mask_fill) {
  const int pad_h = std::max(0, height - image.rows), pad_w = std::max(0, width - image.cols);
  const int top = pad_h / 2, left = pad_w / 2;
  cv::Mat im, m;
  cv::copyMakeBorder(image, im, top, pad_h - top, left, pad_w - left, cv::BORDER_CONSTANT,
                     cv::Scalar::all(0));
  cv::copyMakeBorder(mask, m, top, pad_h - top, left, pad_w - left, cv::BORDER_CONSTANT,
                     cv::Scalar::all(mask_fill));
  const cv::Rect roi((im.cols - width) / 2, (im.rows - height) / 2, width, height);
  *image_out = im(roi).clone();
  *mask_out = m(roi).clone();
}

void ScalePadCrop(const cv::Mat& image, const cv::Mat& mask, double scale, int height, int width,
                  cv::Mat* image_out, cv::Mat* mask_out) {
  const int h = std::max(1, static_cast<int>(image.rows * scale));
  const int w = std::max(1, static_cast<int>(image.cols * scale));
  cv::Mat im, m;
  cv::resize(image, im, cv::Size(w, h), 0, 0, cv::INTER_CUBIC);
  cv::resize(mask, m, cv::Size(w, h), 0, 0, cv::INTER_NEAREST);
  PadAndCenterCrop(im, m, height, width, image_out, mask_out);
}

cv::Rect TightBox(const cv::Mat& mask, uint8_t value) {
  cv::Mat hit = mask == value;
  if (cv::countNonZero(hit) == 0) return cv::Rect();
  return cv::boundingRect(hit);
}

CopyPasteMixer::CopyPasteMixer(const CopyPasteOptions& options) : options_(options) {
  if (options.height <= 0 || options.width <= 0)
    throw std::invalid_argument("CopyPasteMixer: training size must be positive");
  if (!options.continuous_scale && options.scale_factors.empty())
    throw std::invalid_argument("CopyPasteMixer: scale_factors is empty");
  for (double f : options.scale_factors)
    if (!(f > 0)) throw std::invalid_argument("CopyPasteMixer: scale factors must be > 0");
  if (options.continuous_scale && !(options.min_scale > 0 && options.max_scale >= options.min_scale))
    throw std::invalid_argument("CopyPasteMixer: need 0 < min_scale <= max_scale");
}

MixResult CopyPasteMixer::Mix(const Sample& inlier, const OutlierSample& outlier,
                              std::mt19937_64& rng) const {
  const int H = options_.height, W = options_.width;
  if (inlier.image.type() != CV_8UC3 || inlier.labels.type() != CV_8UC1 ||
      inlier.image.size() != inlier.labels.size())
    throw std::invalid_argument("CopyPasteMixer: inlier " + inlier.name +
                                " needs CV_8UC3 image and CV_8UC1 labels of one size");
  if (outlier.image.type() != CV_8UC3 || outlier.mask.type() != CV_8UC1 ||
      outlier.image.size() != outlier.mask.size())
    throw std::invalid_argument("CopyPasteMixer: outlier " + outlier.name +
                                " needs CV_8UC3 image and CV_8UC1 mask of one size");
  MixResult r;
  r.name = inlier.name + "+" + outlier.name;
  MixTrace& t = r.trace;

  // 1. Inlier: flips, pad if small, uniform crop.
  t.hflip = Bernoulli(rng, options_.hflip_probability);
  t.vflip = options_.vflip_probability > 0 && Bernoulli(rng, options_.vflip_probability);
  cv::Mat im = inlier.image, lab = inlier.labels;
  if (t.hflip || t.vflip) {
    const int code = t.hflip && t.vflip ? -1 : (t.hflip ? 1 : 0);
    cv::Mat fi, fl;
    cv::flip(im, fi, code);
    cv::flip(lab, fl, code);
    im = fi;
    lab = fl;
  }
  if (im.rows < H || im.cols < W) {
    cv::Mat pi, pl;
    const int ph = std::max(0, H - im.rows), pw = std::max(0, W - im.cols);
    cv::copyMakeBorder(im, pi, ph / 2, ph - ph / 2, pw / 2, pw - pw / 2, cv::BORDER_CONSTANT,
                       cv::Scalar::all(0));
    cv::copyMakeBorder(lab, pl, ph / 2, ph - ph / 2, pw / 2, pw - pw / 2, cv::BORDER_CONSTANT,
                       cv::Scalar::all(kVoidLabel));
    im = pi;
    lab = pl;
  }
  t.crop_origin.y = static_cast<int>(UniformInt(rng, 0, im.rows - H));
  t.crop_origin.x = static_cast<int>(UniformInt(rng, 0, im.cols - W));
  const cv::Rect crop(t.crop_origin.x, t.crop_origin.y, W, H);
  r.mix_image = im(crop).clone();
  r.mix_labels = lab(crop).clone();

  // The outlier's labels as the paste source and x_out see them.
  cv::Mat source_mask = outlier.mask.clone();
  if (options_.ignore_outlier_background) source_mask.setTo(kVoidLabel, source_mask != kOutlierLabel);

  // 2. Scaled outlier canvas.
  if (options_.continuous_scale)
    t.scale = UniformReal(rng, options_.min_scale, options_.max_scale);
  else
    t.scale = options_.scale_factors[UniformInt(rng, 0, options_.scale_factors.size() - 1)];
  cv::Mat canvas_image, canvas_mask;
  ScalePadCrop(outlier.image, source_mask, t.scale, H, W, &canvas_image, &canvas_mask);

  // 3. Paste the tight box, object pixels only. The position is drawn even when there is no
  //    object so that the draw order never depends on the data.
  t.object_box = TightBox(canvas_mask, kOutlierLabel);
  const int bh = t.object_box.height, bw = t.object_box.width;
  t.paste_origin.y = static_cast<int>(UniformInt(rng, 0, H - bh));
  t.paste_origin.x = static_cast<int>(UniformInt(rng, 0, W - bw));
  if (!t.object_box.empty()) {
    const cv::Rect dst(t.paste_origin.x, t.paste_origin.y, bw, bh);
    const cv::Mat object = canvas_mask(t.object_box) == kOutlierLabel;
    canvas_image(t.object_box).copyTo(r.mix_image(dst), object);
    r.mix_labels(dst).setTo(kOutlierLabel, object);
  }

  // 4. x_out: unscaled, padded / centre-cropped; 254 object, 0 background, 255 pad/ignored.
  PadAndCenterCrop(outlier.image, source_mask, H, W, &r.out_image, &r.out_labels);
  t.gray_out = options_.gray_outlier_probability > 0 &&
               Bernoulli(rng, options_.gray_outlier_probability);
  if (t.gray_out) {
    cv::Mat g;
    cv::cvtColor(r.out_image, g, cv::COLOR_RGB2GRAY);
    cv::cvtColor(g, r.out_image, cv::COLOR_GRAY2RGB);
  }
  return r;
}

}  // namespace flowclas::data
