// The public Detector (include/flowclas/detector.h) over the binaries' TrainedScorer.

#include "flowclas/detector.h"

#include <algorithm>
#include <functional>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "deploy/scoring.h"
#include "graph/parallel.h"

namespace flowclas {

struct Detector::Impl {
  Impl(const std::string& run, const DetectorOptions& options)
      : trained(run, options.encoder, options.formula), threshold(options.threshold) {}
  deploy::TrainedScorer trained;
  float threshold;
};

namespace {

cv::Mat ToRgb(const cv::Mat& image, ColorOrder order) {
  if (image.empty() || image.type() != CV_8UC3)
    throw std::invalid_argument("Detector::Score: expects a non-empty CV_8UC3 image, got type " +
                                std::to_string(image.type()) + " of " + std::to_string(image.cols) +
                                " x " + std::to_string(image.rows));
  if (order == ColorOrder::kRgb) return image;
  cv::Mat rgb;
  cv::cvtColor(image, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

}  // namespace

Detector::Detector(const std::string& run_or_checkpoint, const DetectorOptions& options) {
  if (options.threads > 0) SetNumThreads(options.threads);
  impl_ = std::make_unique<Impl>(run_or_checkpoint, options);
}

Detector::~Detector() = default;
Detector::Detector(Detector&&) noexcept = default;
Detector& Detector::operator=(Detector&&) noexcept = default;

Detection Detector::Score(const cv::Mat& image, ColorOrder order) const {
  deploy::ScoredImage scored = impl_->trained.scorer().Score(ToRgb(image, order));
  Detection d;
  d.anomaly = std::move(scored.scores);
  d.log_likelihood = std::move(scored.log_likelihood);
  d.mask = d.anomaly >= impl_->threshold;
  return d;
}

float Detector::ThresholdAtFalsePositiveRate(const std::vector<cv::Mat>& inlier_images,
                                             double false_positive_rate, ColorOrder order) const {
  if (inlier_images.empty() || !(false_positive_rate > 0 && false_positive_rate < 1))
    throw std::invalid_argument(
        "Detector::ThresholdAtFalsePositiveRate: needs inlier images and a rate in (0, 1)");
  std::vector<float> scores;
  for (const cv::Mat& image : inlier_images) {
    const cv::Mat s = impl_->trained.scorer().Score(ToRgb(image, order)).scores;
    scores.insert(scores.end(), s.begin<float>(), s.end<float>());
  }
  // The k-th highest score: k pixels (a fraction false_positive_rate) reach it.
  const size_t k = std::max<size_t>(1, static_cast<size_t>(false_positive_rate * scores.size()));
  std::nth_element(scores.begin(), scores.begin() + (k - 1), scores.end(), std::greater<float>());
  return scores[k - 1];
}

float Detector::threshold() const { return impl_->threshold; }
void Detector::set_threshold(float threshold) { impl_->threshold = threshold; }
const std::string& Detector::checkpoint_path() const { return impl_->trained.checkpoint_path(); }
std::string Detector::encoder_name() const { return impl_->trained.encoder().name(); }

}  // namespace flowclas
