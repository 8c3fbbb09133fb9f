#ifndef FLOWCLAS_DETECTOR_H_
#define FLOWCLAS_DETECTOR_H_

// The FlowCLAS detector for use from other programs: load a trained run, score images.
// This is the one public header of the installed package (find_package(FlowClas), target
// FlowClas::flowclas); it needs only the standard library and OpenCV's core module.
//
//   #include <flowclas/detector.h>
//   #include <opencv2/imgcodecs.hpp>
//
//   int main(int argc, char** argv) {
//     try {
//       flowclas::Detector detector(argv[1]);                 // run folder or checkpoint.bin
//       const cv::Mat frame = cv::imread(argv[2]);            // BGR, any size
//       const flowclas::Detection d = detector.Score(frame);  // at frame's own size
//       double worst = 0;
//       cv::minMaxLoc(d.anomaly, nullptr, &worst);
//       std::printf("max anomaly %.3f, %d anomalous pixels at threshold %.3f\n", worst,
//                   cv::countNonZero(d.mask), detector.threshold());
//     } catch (const std::exception& e) {                     // same messages as flowclas_infer
//       std::fprintf(stderr, "%s\n", e.what());
//       return 1;
//     }
//   }
//
// Scoring is the one of flowclas_infer / flowclas_eval (deploy/scoring.h): the image is padded to
// the encoder's input multiple, encoded, run through the input LayerNorm, the flow and the base
// density; the official score 1 - exp(mean_c(-u^2/2 - log sigma)) is upsampled bilinearly to the
// padded size and the padding cropped away.
//
// Threshold: the mask is `anomaly >= threshold()`. A run has no threshold of its own (the
// benchmarks' F1 thresholds of flowclas_eval are chosen on test data), so it is the caller's:
// DetectorOptions::threshold, or ThresholdAtFalsePositiveRate() on anomaly-free images of the
// deployment (the score that a given fraction of their pixels reach), then set_threshold().
//
// Thread safety: a loaded Detector is safe to Score from several threads at once (the model and
// the encoder are only read; the compute pool is shared and serialises its jobs). set_threshold()
// must not run concurrently with Score().
//
// Errors are exceptions (std::invalid_argument, std::runtime_error and their kin) whose what()
// is the message the binaries print: the checkpoint or encoder at fault, or the image rejected.

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include <flowclas/version.h>

namespace flowclas {

enum class ColorOrder { kBgr, kRgb };  // channel order of a CV_8UC3 image (cv::imread gives BGR)

struct DetectorOptions {
  std::string encoder;               // encoder spec; empty: the one the run was trained with
  std::string formula = "official";  // "official" | "paper" (section 6 of the method) | "density"
  float threshold = 0.5f;            // mask = anomaly >= threshold
  int threads = 0;  // > 0: resizes the process-wide compute pool (before any scoring starts)
};

struct Detection {
  cv::Mat anomaly;         // CV_32FC1 at the image's size, 1 - p: higher = more anomalous, at
                           // most 1 (below 0 only where the per-dimension density p exceeds 1)
  cv::Mat log_likelihood;  // CV_32FC1 log p_Z per feature cell (the padded image's grid)
  cv::Mat mask;            // CV_8UC1 at the image's size: 255 where anomaly >= threshold
};

class FLOWCLAS_API Detector {
 public:
  // Loads a run folder (its checkpoint.bin) or a checkpoint file and its encoder.
  explicit Detector(const std::string& run_or_checkpoint, const DetectorOptions& options = {});
  ~Detector();
  Detector(Detector&&) noexcept;
  Detector& operator=(Detector&&) noexcept;

  // image: CV_8UC3 in `order`, any size.
  Detection Score(const cv::Mat& image, ColorOrder order = ColorOrder::kBgr) const;

  // The anomaly score reached by a fraction `false_positive_rate` (in (0, 1)) of the pixels of
  // `inlier_images` (anomaly-free frames of the deployment): the threshold at that pixel FPR.
  float ThresholdAtFalsePositiveRate(const std::vector<cv::Mat>& inlier_images,
                                     double false_positive_rate,
                                     ColorOrder order = ColorOrder::kBgr) const;

  float threshold() const;
  void set_threshold(float threshold);
  const std::string& checkpoint_path() const;
  std::string encoder_name() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace flowclas

#endif  // FLOWCLAS_DETECTOR_H_
