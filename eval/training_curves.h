#ifndef FLOWCLAS_EVAL_TRAINING_CURVES_H_
#define FLOWCLAS_EVAL_TRAINING_CURVES_H_

// The training curves of a run, from its log.jsonl (train/training_run.h: one JSON object per
// step), as one figure: a grid of panels, x = step, one line per series.
//
//   loss                          the total
//   L_ml                          before alpha
//   L_con, L_ce, L_Lovasz         before their weights (those the mode has)
//   learning rate                 the schedule's (every AdamW group shares it)
//   segmentation weights' scale   the factor on w_ce and w_Lovasz, in a run that fades them
//   contrastive N                 each sampled set's size
//   log10 |g|, all                the step's gradient norm (before clipping) and, on diagnosed
//                                 steps (train/diagnostics.h), each term's weighted gradient's
//   log10 |g|, flow / heads       each term's, on the flow's and on the heads' parameters
//   cosine, all / flow / heads    between the terms' gradients, per pair, in [-1, 1]
// A series (a term, a pair) has one colour in every panel.
// A series that is 0 at every step is left out (the log's terms a mode does not have, the cosine
// of the two heads, which share no parameter), and so is a panel left with none (no diagnostics,
// a mode without L_con); norms are drawn as log10 (they span decades). The panels fill a grid of
// ceil(sqrt(n)) columns.
//
//   const std::vector<CurvePanel> panels = ReadTrainingCurves("runs/latest/log.jsonl");
//   WriteRgbPng("runs/latest/curves.png", RenderTrainingCurves(panels));   // 1200 x 900

#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace flowclas::eval {

struct CurveSeries {
  std::string label;
  std::vector<cv::Point2d> points;  // (step, value), in step order
};

struct CurvePanel {
  std::string title;
  std::vector<CurveSeries> series;
};

// Throws std::runtime_error "<path>: cannot read" or "<path>:<line>: <problem>" for a line that
// is not a JSON object with an integer "step" (a line torn by a kill, a file that is no log), and
// "<path>: no steps logged" for an empty log.
std::vector<CurvePanel> ReadTrainingCurves(const std::string& path);

struct CurvesOptions {
  int width = 1200;
  int height = 900;
};

// The panels in a grid on one RGB image of exactly options.width x options.height.
cv::Mat RenderTrainingCurves(const std::vector<CurvePanel>& panels,
                             const CurvesOptions& options = {});

}  // namespace flowclas::eval

#endif  // FLOWCLAS_EVAL_TRAINING_CURVES_H_
