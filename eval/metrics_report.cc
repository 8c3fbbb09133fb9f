#include "eval/metrics_report.h"

#include <algorithm>
#include <cstdio>
#include <sstream>

#include "graph/atomic_file.h"

namespace flowclas::eval {

namespace {

std::string Percent(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.2f", 100 * v);
  return buf;
}

// Display width of UTF-8 text: its code points (continuation bytes 10xxxxxx do not count).
size_t Width(const std::string& s) {
  return static_cast<size_t>(std::count_if(
      s.begin(), s.end(), [](char c) { return (static_cast<unsigned char>(c) & 0xc0) != 0x80; }));
}

// Left-aligned (text) or right-aligned (numbers) Markdown cells padded to a common width.
std::string Table(const std::vector<std::vector<std::string>>& cells,
                  const std::vector<bool>& right) {
  std::vector<size_t> width(cells.front().size(), 3);
  for (const auto& row : cells) {
    for (size_t c = 0; c < row.size(); ++c) width[c] = std::max(width[c], Width(row[c]));
  }
  auto pad = [&](const std::string& s, size_t c) {
    const std::string fill(width[c] - Width(s), ' ');
    return right[c] ? fill + s : s + fill;
  };
  std::ostringstream out;
  for (size_t r = 0; r < cells.size(); ++r) {
    out << "|";
    for (size_t c = 0; c < cells[r].size(); ++c) out << " " << pad(cells[r][c], c) << " |";
    out << "\n";
    if (r == 0) {
      out << "|";
      for (size_t c = 0; c < width.size(); ++c) {
        out << (right[c] ? std::string(width[c] + 1, '-') + ":" : std::string(width[c] + 2, '-'))
            << "|";
      }
      out << "\n";
    }
  }
  return out.str();
}

}  // namespace

std::string MetricsMarkdown(const std::vector<DatasetMetrics>& rows) {
  std::vector<std::vector<std::string>> cells = {{"Dataset", "Mode", "AUPRC", "AP", "FPR95",
                                                  "AUROC", "F1 (thr)", "anomaly px", "inlier px",
                                                  "void px"}};
  const std::vector<bool> right = {false, false, true, true, true, true, false, true, true, true};
  std::ostringstream notes;
  for (const DatasetMetrics& row : rows) {
    const PixelMetrics& m = row.metrics;
    std::vector<std::string> r = {row.dataset, m.mode};
    if (m.defined()) {
      char f1[64];
      std::snprintf(f1, sizeof(f1), "%.2f (%.4g)", 100 * m.best_f1, m.f1_threshold);
      r.insert(r.end(), {Percent(m.auprc), Percent(m.ap), Percent(m.fpr95), Percent(m.auroc), f1});
    } else {
      r.insert(r.end(), {"—", "—", "—", "—", "—"});
      notes << "- " << row.dataset << ": " << m.problem << "\n";
    }
    r.insert(r.end(), {std::to_string(m.counts.anomaly), std::to_string(m.counts.inlier),
                       std::to_string(m.counts.void_pixels)});
    if (!m.note.empty()) notes << "- " << row.dataset << ": " << m.note << "\n";
    cells.push_back(std::move(r));
  }
  std::ostringstream out;
  out << Table(cells, right);
  out << "\nAUPRC: trapezoidal area under the PR curve (the paper's metric); AP: step-wise average "
         "precision (SMIYC / Fishyscapes / scikit-learn); FPR at TPR "
      << (rows.empty() ? 95 : static_cast<int>(100 * rows.front().metrics.tpr_target + 0.5))
      << "%; all in %. Void (255) pixels are excluded.\n";
  if (!notes.str().empty()) out << "\n" << notes.str();
  return out.str();
}

nlohmann::json MetricsJson(const std::vector<DatasetMetrics>& rows) {
  nlohmann::json list = nlohmann::json::array();
  for (const DatasetMetrics& row : rows) {
    const PixelMetrics& m = row.metrics;
    nlohmann::json j;
    j["dataset"] = row.dataset;
    j["mode"] = m.mode;
    j["defined"] = m.defined();
    j["problem"] = m.problem;
    j["note"] = m.note;
    j["tpr_target"] = m.tpr_target;
    const nlohmann::json null;
    j["auprc"] = m.defined() ? nlohmann::json(m.auprc) : null;
    j["ap"] = m.defined() ? nlohmann::json(m.ap) : null;
    j["fpr95"] = m.defined() ? nlohmann::json(m.fpr95) : null;
    j["auroc"] = m.defined() ? nlohmann::json(m.auroc) : null;
    j["best_f1"] = m.defined() ? nlohmann::json(m.best_f1) : null;
    j["f1_threshold"] = m.defined() ? nlohmann::json(m.f1_threshold) : null;
    j["f1_precision"] = m.defined() ? nlohmann::json(m.f1_precision) : null;
    j["f1_recall"] = m.defined() ? nlohmann::json(m.f1_recall) : null;
    j["num_points"] = m.num_points;
    j["pixels"] = {
        {"anomaly", m.counts.anomaly}, {"inlier", m.counts.inlier}, {"void", m.counts.void_pixels}};
    list.push_back(std::move(j));
  }
  return {{"datasets", list}};
}

void WriteMetricsReport(const std::string& markdown_path, const std::string& json_path,
                        const std::vector<DatasetMetrics>& rows) {
  if (!markdown_path.empty()) WriteFileAtomically(markdown_path, MetricsMarkdown(rows));
  if (!json_path.empty()) WriteFileAtomically(json_path, MetricsJson(rows).dump(2) + "\n");
}

}  // namespace flowclas::eval
