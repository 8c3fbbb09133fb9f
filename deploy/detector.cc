// The public Detector (include/flowclas/detector.h) over the binaries' TrainedScorer.

#include "flowclas/detector.h"

#include <algorithm>
#include <functional>
#include <opencv2/core/check.hpp>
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

// `image` in RGB order; `what` names it in the error ("Detector::Score: the image").
cv::Mat ToRgb(const cv::Mat& image, ColorOrder order, const std::string& what) {
  if (image.empty() || image.type() != CV_8UC3)
    throw std::invalid_argument(what + " is " + std::to_string(image.cols) + " x " +
                                std::to_string(image.rows) + " " + cv::typeToString(image.type()) +
                                ", expected a non-empty CV_8UC3 image");
  if (order == ColorOrder::kRgb) return image;
  cv::Mat rgb;
  cv::cvtColor(image, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

}  // namespace

void SetComputeThreads(int threads) { SetNumThreads(threads); }

Detector::Detector(const std::string& run_or_checkpoint, const DetectorOptions& options)
    : impl_(std::make_unique<Impl>(run_or_checkpoint, options)) {}

Detector::~Detector() = default;
Detector::Detector(Detector&&) noexcept = default;
Detector& Detector::operator=(Detector&&) noexcept = default;

Detection Detector::Score(const cv::Mat& image, ColorOrder order) const {
  deploy::ScoredImage scored =
      impl_->trained.scorer().Score(ToRgb(image, order, "Detector::Score: the image"));
  Detection d;
  d.anomaly = std::move(scored.scores);
  d.log_likelihood = std::move(scored.log_likelihood);
  d.mask = d.anomaly >= impl_->threshold;
  return d;
}

float Detector::ThresholdAtFalsePositiveRate(const std::vector<cv::Mat>& inlier_images,
                                             double false_positive_rate, ColorOrder order) const {
  const std::string where = "Detector::ThresholdAtFalsePositiveRate: ";
  if (inlier_images.empty()) throw std::invalid_argument(where + "no inlier images");
  if (!(false_positive_rate > 0 && false_positive_rate < 1))
    throw std::invalid_argument(where + "false_positive_rate " +
                                std::to_string(false_positive_rate) + " is not in (0, 1)");
  std::vector<float> scores;
  for (size_t i = 0; i < inlier_images.size(); ++i) {
    const cv::Mat rgb = ToRgb(inlier_images[i], order, where + "inlier image " + std::to_string(i));
    const cv::Mat s = impl_->trained.scorer().Score(rgb).scores;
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
