#ifndef FLOWCLAS_TRAIN_DIAGNOSTICS_H_
#define FLOWCLAS_TRAIN_DIAGNOSTICS_H_

// The balance of the loss terms on one training step: the gradient each term alone puts on the
// parameters, how the terms' gradients agree, and how big the contrastive sets were.
//
// For each term t that is on with a non-zero weight (HybridResult::weighted: L_ml, L_outlier_nll,
// L_con, L_ce, L_Lovasz, as the mode has them), its weighted gradient
//   g_t = w_t d L_t / d theta            (the total's gradient is sum_t g_t)
// comes from one Backward from L_t's value, seeded with w_t, on the step's tape kept alive
// (BackwardOptions::retain_tape); the gradients are copied out, then cleared, so the step's own
// Backward afterwards starts from cleared gradients as it always does and the trajectory is
// unchanged bit for bit. Cost: one extra reverse pass per term, and a copy of every parameter's
// gradient per term (memory: terms x parameters floats). Measured on the synthetic default (full
// mode, 4 terms, 2 threads): 1.5 s in DiagnoseTerms, a diagnosed step 3.4 s against 1.3 s.
//
// Per parameter group — "flow" (LayerNorm, flow, base: what the anomaly score uses), "heads"
// (projection + segmentation, FlowClasModel::HeadParameters) and "all" — it reports
//   norm[group][t]          = ||g_t||_2 over the group's parameters
//   cosine[group]["t/u"]    = <g_t, g_u> / (||g_t|| ||g_u||),  t before u in the order above
// A term whose gradient is exactly zero on a group (L_ml on the heads; L_con on a step without
// contrastive pairs) is left out of that group, and so are its cosines; a group no term reaches
// (the heads of the baseline) is left out. On the heads, L_con (projection head) and the
// segmentation terms share no parameter, so their cosine there is exactly 0. In a data-parallel run
// the gradients are averaged over the ranks first (as the step's are), and the contrastive sizes
// are the sums over the ranks' sets (each rank contrasts its own N_r-row sets, so "n" is the log
// line's, sum_r N_r, and the pairs are those the ranks' losses hold together; not the sizes of one
// set drawn from the whole batch).
//
//   StepDiagnostics d = DiagnoseTerms(result, model, group);   // before Backward(result.loss)
//   log_line["diagnostics"] = ToJson(d);

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "dist/process_group.h"
#include "layers/flowclas_model.h"
#include "losses/hybrid_objective.h"

namespace flowclas::train {

// The sets of the supervised InfoNCE (losses/info_nce.h) for a given N and background use.
struct ContrastiveSizes {
  int64_t n = 0;          // each sampled set's size
  int64_t anchors = 0;    // 2N: mix outliers + mix inliers
  int64_t contrast = 0;   // 3N, or 4N with x_out background
  int64_t positives = 0;  // (anchor, positive) pairs over all anchors, self excluded
  int64_t negatives = 0;  // (anchor, negative) pairs over all anchors
};
ContrastiveSizes ContrastiveSizesOf(int64_t n, bool background);

struct StepDiagnostics {
  // group -> term key ("ml", "outlier_nll", "con", "ce", "lovasz": the log's names) -> value
  std::map<std::string, std::map<std::string, double>> norm;
  // group -> "t/u" -> cosine in [-1, 1]
  std::map<std::string, std::map<std::string, double>> cosine;
  bool contrastive = false;  // L_con is on: `sets` holds its sizes
  ContrastiveSizes sets;     // summed over the ranks
  double seconds = 0;  // the extra reverse passes and copies
};

// `result`: the step's objective, its tape not yet run backward; every parameter's gradient must
// be clear (as between steps) and is clear again on return. `group`: the ranks (null: one
// process); every rank must call it on the same step.
StepDiagnostics DiagnoseTerms(const HybridResult<float>& result, const FlowClasModel<float>& model,
                              const dist::ProcessGroup* group);

// {"grad_norm": {group: {term: norm}}, "cosine": {group: {"t/u": c}},
//  "contrastive": {"n", "anchors", "contrast", "positives", "negatives"} (with L_con), "seconds"}
nlohmann::json ToJson(const StepDiagnostics& diagnostics);

}  // namespace flowclas::train

#endif  // FLOWCLAS_TRAIN_DIAGNOSTICS_H_
