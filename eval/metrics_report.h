#ifndef FLOWCLAS_EVAL_METRICS_REPORT_H_
#define FLOWCLAS_EVAL_METRICS_REPORT_H_

// The metrics table of an evaluation run, for people (Markdown) and programs (JSON).
//
//   std::vector<DatasetMetrics> rows = {{"fs_static", exact.Compute()},
//                                       {"allo", binned.Compute()}};
//   WriteMetricsReport("run/metrics.md", "run/metrics.json", rows);
//
// Markdown (percentages with two decimals, as the paper reports them):
//   | Dataset   | Mode  | AUPRC | AP    | FPR95 | AUROC | F1 (thr)      | anomaly px | inlier px |
//   void px |
//   |-----------|-------|------:|------:|------:|------:|---------------|-----------:|----------:|--------:|
//   | fs_static | exact | 88.80 | 88.71 |  0.70 | 99.61 | 83.10 (0.912) |     123456 |  98765432 |
//   11111 |
// An undefined row shows "—" and its problem is listed under the table, as are notes.
// JSON: {"datasets": [{"dataset", "mode", "defined", "problem", "note", "auprc", "ap",
// "fpr95", "tpr_target", "auroc", "best_f1", "f1_threshold", "f1_precision", "f1_recall",
// "num_points", "pixels": {"anomaly", "inlier", "void"}}]}; metric values are fractions in [0, 1]
// at full precision, null when undefined.

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "eval/pixel_metrics.h"

namespace flowclas::eval {

struct DatasetMetrics {
  std::string dataset;
  PixelMetrics metrics;
};

std::string MetricsMarkdown(const std::vector<DatasetMetrics>& rows);
nlohmann::json MetricsJson(const std::vector<DatasetMetrics>& rows);

// Writes both files atomically; an empty path skips that file.
void WriteMetricsReport(const std::string& markdown_path, const std::string& json_path,
                        const std::vector<DatasetMetrics>& rows);

}  // namespace flowclas::eval

#endif  // FLOWCLAS_EVAL_METRICS_REPORT_H_
