#include "eval/pixel_metrics.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace flowclas::eval {

std::string UndefinedReason(const PixelCounts& counts) {
  if (counts.anomaly > 0 && counts.inlier > 0) return "";
  std::ostringstream msg;
  msg << "undefined: the evaluated pixels hold "
      << (counts.anomaly == 0 && counts.inlier == 0 ? "neither anomaly (1) nor inlier (0) pixels"
          : counts.anomaly == 0                     ? "no anomaly (label 1) pixel"
                                                    : "no inlier (label 0) pixel")
      << " (anomaly " << counts.anomaly << ", inlier " << counts.inlier << ", void "
      << counts.void_pixels << "); AUPRC, AP, AUROC and FPR95 need both classes";
  return msg.str();
}

CurveIntegrator::CurveIntegrator(int64_t positives, int64_t negatives, const Options& options)
    : positives_(positives), negatives_(negatives), options_(options) {
  if (positives <= 0 || negatives <= 0) {
    throw std::invalid_argument("CurveIntegrator: needs positives > 0 and negatives > 0, got " +
                                std::to_string(positives) + " and " + std::to_string(negatives));
  }
  out_.tpr_target = options.tpr_target;
  out_.fpr95 = 1.0;
  if (options.roc_starts_at_origin) have_roc_point_ = true;  // (0, 0)
}

void CurveIntegrator::CloseRecallRun() {
  if (run_tps_ == 0) return;
  const double recall = static_cast<double>(run_tps_) / positives_;
  out_.auprc += (recall - prev_recall_) * (prev_anchor_precision_ + run_last_precision_) / 2;
  prev_recall_ = recall;
  prev_anchor_precision_ = run_first_precision_;
  run_tps_ = 0;
}

void CurveIntegrator::Add(int64_t tps, int64_t fps, float threshold) {
  if (any_point_ && !(threshold < last_threshold_ && tps >= last_tps_ && fps >= last_fps_)) {
    std::ostringstream msg;
    msg << "CurveIntegrator::Add: points must come with decreasing thresholds and non-decreasing "
        << "counts; got threshold " << threshold << " (tps " << tps << ", fps " << fps << ") after "
        << last_threshold_ << " (tps " << last_tps_ << ", fps " << last_fps_ << ")";
    throw std::invalid_argument(msg.str());
  }
  if (tps > positives_ || fps > negatives_ || tps < 0 || fps < 0) {
    throw std::invalid_argument("CurveIntegrator::Add: counts exceed the class totals");
  }
  any_point_ = true;
  last_tps_ = tps;
  last_fps_ = fps;
  last_threshold_ = threshold;
  ++out_.num_points;

  const double predicted = static_cast<double>(tps + fps);
  const double precision = predicted > 0 ? tps / predicted : 0.0;
  const double recall = static_cast<double>(tps) / positives_;
  const double fpr = static_cast<double>(fps) / negatives_;

  // AUPRC: points with recall 0 share the run of the (0, 1) endpoint, which is its anchor.
  if (tps > 0) {
    if (tps != run_tps_) {
      CloseRecallRun();
      run_tps_ = tps;
      run_first_precision_ = precision;
    }
    run_last_precision_ = precision;
  }

  out_.ap += (recall - prev_ap_recall_) * precision;
  prev_ap_recall_ = recall;

  if (have_roc_point_) out_.auroc += (fpr - prev_fpr_) * (recall + prev_tpr_) / 2;
  have_roc_point_ = true;
  prev_fpr_ = fpr;
  prev_tpr_ = recall;

  if (!fpr_found_ && recall >= options_.tpr_target) {
    fpr_found_ = true;  // fpr never decreases along the stream: the first hit is the minimum
    out_.fpr95 = fpr;
  }

  const double f1 = 2 * precision * recall / (precision + recall + 1e-10);
  if (f1 >= out_.best_f1) {
    out_.best_f1 = f1;
    out_.f1_threshold = threshold;
    out_.f1_precision = precision;
    out_.f1_recall = recall;
  }

  last_point_ = {recall, precision, fpr, threshold};
  const int64_t bin = static_cast<int64_t>(std::floor(recall * options_.plot_points));
  if (tps > 0 && bin != last_plot_bin_) {
    out_.pr_curve.push_back(last_point_);
    last_plot_bin_ = bin;
  }
}

PixelMetrics CurveIntegrator::Finish() {
  CloseRecallRun();
  if (any_point_ && last_tps_ > 0 &&
      (out_.pr_curve.empty() || out_.pr_curve.back().threshold != last_point_.threshold)) {
    out_.pr_curve.push_back(last_point_);
  }
  return out_;
}

}  // namespace flowclas::eval
