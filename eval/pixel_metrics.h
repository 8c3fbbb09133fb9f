#ifndef FLOWCLAS_EVAL_PIXEL_METRICS_H_
#define FLOWCLAS_EVAL_PIXEL_METRICS_H_

// The result of a pixel-level anomaly evaluation (exact or binned) and the one routine both modes
// share: integrating a stream of operating points into AUPRC, AP, AUROC, FPR95 and the
// F1-optimal threshold.
//
// An operating point is (tps, fps) = the anomaly / inlier pixels with `score >= threshold`.
// Feed them with strictly decreasing thresholds (so tps and fps never decrease):
//
//   CurveIntegrator curve(/*positives=*/P, /*negatives=*/N, {});
//   curve.Add(/*tps=*/0, /*fps=*/1, 0.8f);   // scores 0.8 (inlier), 0.7, 0.5 (anomalies), 0
//   (inlier) curve.Add(1, 1, 0.7f); curve.Add(2, 1, 0.5f); curve.Add(2, 2, 0.0f); PixelMetrics m =
//   curve.Finish();         // auprc 0.625, ap 0.5833, auroc 0.5, fpr95 0.5
//
// With precision P_k = tps/(tps+fps) (0 when nothing is predicted), recall R_k = tps/P,
// TPR = R, FPR = fps/N, and k running over the points in decreasing threshold order:
//   AP    = sum_k (R_k - R_{k-1}) P_k, R_0 = 0           (scikit-learn, SMIYC, Fishyscapes)
//   AUPRC = trapezoid area under the PR curve exactly as torchmetrics `auc(recall, precision,
//           reorder=True)` computes it on `BinaryPrecisionRecallCurve` output (the paper's
//           number): the curve is the points in increasing-threshold order plus an endpoint
//           (recall 0, precision 1), stably sorted by recall. Within a run of equal recall that
//           keeps increasing-threshold order, so the trapezoid between recall levels r_a < r_b
//           joins the *highest*-threshold point of r_a (the endpoint, precision 1, for r_a = 0)
//           to the *lowest*-threshold point of r_b.
//   AUROC = trapezoid over (FPR, TPR), starting at (0, 0) when Options::roc_starts_at_origin
//           (torchmetrics adds that point in exact mode, not in binned mode).
//   FPR95 = min FPR over the points with TPR >= 0.95; 1.0 when there is none.
//   F1    = 2 P R / (P + R + 1e-10) (the official F1Threshold); ties go to the lowest threshold,
//           as torch.argmax over the increasing-threshold curve picks the first maximum.

#include <cstdint>
#include <string>
#include <vector>

#include "eval/pixel_labels.h"

namespace flowclas::eval {

// One point of the PR curve kept for plotting.
struct PrPoint {
  double recall = 0;
  double precision = 0;
  double fpr = 0;
  float threshold = 0;
};

struct PixelMetrics {
  std::string mode;     // "exact" or "binned"
  PixelCounts counts;   // pixels seen (void included, never scored)
  std::string problem;  // non-empty: the metrics are undefined and this says why
  std::string note;     // informational (e.g. how many images were sigmoid-mapped)

  double auprc = 0;  // paper's AUPRC (torchmetrics trapezoid), see above
  double ap = 0;     // step-wise average precision (scikit-learn / SMIYC)
  double auroc = 0;
  double fpr95 = 1;  // FPR at the TPR target (0.95 unless CurveIntegrator::Options says so)
  double tpr_target = 0.95;

  double best_f1 = 0;  // the F1-optimal operating point of the curve
  float f1_threshold = 0;
  double f1_precision = 0;
  double f1_recall = 0;

  int64_t num_points = 0;         // operating points integrated (distinct thresholds if exact)
  std::vector<PrPoint> pr_curve;  // thinned PR curve, decreasing threshold (for plots)

  bool defined() const { return problem.empty(); }
};

// The "undefined" message of a set without anomaly or without inlier pixels ("" if both exist).
std::string UndefinedReason(const PixelCounts& counts);

class CurveIntegrator {
 public:
  struct Options {
    bool roc_starts_at_origin = true;  // exact mode: true; binned mode: false (torchmetrics)
    double tpr_target = 0.95;
    int plot_points = 1000;  // keeps about one point per 1/plot_points of recall
  };

  // positives, negatives > 0, or std::invalid_argument.
  CurveIntegrator(int64_t positives, int64_t negatives, const Options& options);

  // The next operating point; thresholds must decrease and tps/fps not decrease from call to call
  // (std::invalid_argument otherwise).
  void Add(int64_t tps, int64_t fps, float threshold);

  // The integrated metrics (mode, counts, problem and note are left for the caller to fill).
  PixelMetrics Finish();

 private:
  void CloseRecallRun();

  int64_t positives_;
  int64_t negatives_;
  Options options_;
  PixelMetrics out_;
  bool any_point_ = false;
  int64_t last_tps_ = 0;
  int64_t last_fps_ = 0;
  float last_threshold_ = 0;
  // AUPRC: the previous recall level and the precision it is joined with (see the header).
  double prev_recall_ = 0;
  double prev_anchor_precision_ = 1;
  int64_t run_tps_ = 0;             // tps of the open run of equal recall (0: none open)
  double run_first_precision_ = 0;  // at its highest threshold
  double run_last_precision_ = 0;   // at its lowest threshold so far
  // AP, AUROC.
  double prev_ap_recall_ = 0;
  bool have_roc_point_ = false;
  double prev_fpr_ = 0;
  double prev_tpr_ = 0;
  bool fpr_found_ = false;
  int64_t last_plot_bin_ = -1;
  PrPoint last_point_;
};

}  // namespace flowclas::eval

#endif  // FLOWCLAS_EVAL_PIXEL_METRICS_H_
