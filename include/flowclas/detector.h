#ifndef FLOWCLAS_DETECTOR_H_
#define FLOWCLAS_DETECTOR_H_

// The FlowCLAS detector for use from other programs: load a trained run, score images.
// The public API of the installed package (find_package(FlowClas), target FlowClas::flowclas),
// with flowclas/score_formula.h; it needs only the standard library and OpenCV's core module.
//
//   #include <flowclas/detector.h>
//   #include <opencv2/imgcodecs.hpp>
//
//   int main(int argc, char** argv) {
//     try {
//       flowclas::SetComputeThreads(4);                        // optional, before any scoring
//       const flowclas::Detector detector(argv[1],             // run folder or checkpoint.bin
//                                         {.formula = flowclas::ScoreFormula::kOfficial,
//                                          .threshold = 0.6f});
//       const cv::Mat frame = cv::imread(argv[2]);            // BGR, any size
//       const flowclas::Detection d = detector.Score(frame);  // at frame's own size
//       double worst = 0;
//       cv::minMaxLoc(d.anomaly, nullptr, &worst);
//       std::printf("max anomaly %.3f, %d anomalous pixels at threshold %.3f\n", worst,
//                   cv::countNonZero(d.mask), detector.threshold());
//     } catch (const std::exception& e) {  // names the file, image or option at fault
//       std::fprintf(stderr, "%s\n", e.what());
//       return 1;
//     }
//   }
//
// Scoring is the one of flowclas_infer / flowclas_eval (the same code, bit for bit): the image is
// padded to the encoder's input multiple, encoded, run once through the input LayerNorm, the flow
// and the base density, which give both outputs: the score of DetectorOptions::formula
// (flowclas/score_formula.h; the official 1 - exp(mean_c(-u^2/2 - log sigma)) by default) is
// upsampled bilinearly to the padded size and the padding cropped away, and log p_Z stays per
// feature cell.
//
// Threshold: the mask is `anomaly >= threshold()`. A run has no threshold of its own (the
// benchmarks' F1 thresholds of flowclas_eval are chosen on test data), so it is the caller's:
// DetectorOptions::threshold, or ThresholdAtFalsePositiveRate() on anomaly-free images of the
// deployment (the score that a given fraction of their pixels reach), then set_threshold().
//
// Threads: the computation runs on one process-wide compute pool that every Detector shares; its
// size is a setting of the process, SetComputeThreads(), not of a detector. A loaded Detector is
// safe to Score from several threads at once (the model and the encoder are only read; a call
// that finds the pool busy runs its work on its own thread, with the same results).
// set_threshold() must not run concurrently with Score(), nor SetComputeThreads() with either.
//
// Errors are exceptions (std::invalid_argument, std::runtime_error and their kin) whose what()
// names what is at fault: the run folder or checkpoint file (missing, unreadable, not a FlowCLAS
// model, or a released checkpoint that stores no encoder while DetectorOptions::encoder is
// empty), the encoder spec (unknown, its files missing, its channels not the model's), the image
// (not a non-empty CV_8UC3), or the argument out of range.

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include <flowclas/score_formula.h>
#include <flowclas/version.h>

namespace flowclas {

enum class ColorOrder { kBgr, kRgb };  // channel order of a CV_8UC3 image (cv::imread gives BGR)

// Sets the size of the process-wide compute pool that scoring runs on (the flow, the built-in and
// the DINOv2 encoders; an OpenCV DNN encoder runs on OpenCV's threads, cv::setNumThreads), in
// threads, the calling one included; threads <= 0 restores the default: $FLOWCLAS_NUM_THREADS
// when set, else the number of cores. One setting for the whole process and every Detector in it:
// call it before scoring starts, never while a Score() runs. The results do not depend on it.
FLOWCLAS_API void SetComputeThreads(int threads);

struct DetectorOptions {
  std::string encoder;  // encoder spec; empty: the one the run was trained with (required for a
                        // released FlowCLAS .ckpt, which stores none)
  ScoreFormula formula = ScoreFormula::kOfficial;  // the score's formula (score_formula.h)
  float threshold = 0.5f;                          // mask = anomaly >= threshold
};

struct Detection {
  cv::Mat anomaly;         // CV_32FC1 at the image's size, 1 - p: higher = more anomalous, at
                           // most 1 (below 0 only where the per-dimension density p exceeds 1)
  cv::Mat log_likelihood;  // CV_32FC1 log p_Z per feature cell (the padded image's grid)
  cv::Mat mask;            // CV_8UC1 at the image's size: 255 where anomaly >= threshold
};

class FLOWCLAS_API Detector {
 public:
  // Loads a run folder (its checkpoint.bin) or a checkpoint file (ours, or a released FlowCLAS
  // .ckpt) and its encoder.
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
