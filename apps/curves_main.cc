// flowclas_curves: a training run's curves as one PNG, from its log.jsonl.
//
//   flowclas_curves --run=runs/latest                  # writes runs/latest/curves.png
//   flowclas_curves --run=runs/a/log.jsonl --out=a.png
//
// One panel per quantity (eval/training_curves.h): the total loss, each term, the learning rate,
// the contrastive N, the gradient norms (the step's and, with flowclas_train --diagnose_every,
// each term's on all parameters, the flow and the heads) and the cosines between the terms'
// gradients; x = step. The figure is --width x --height (1200 x 900 by default). It reads the log
// only, so it can draw a run that is still training. A separate binary rather than a flowclas_eval
// option: flowclas_eval scores benchmarks with a model, this needs neither. Prints the PNG's path.
#include <gflags/gflags.h>

#include <filesystem>
#include <iostream>

#include "apps/app_main.h"
#include "eval/rgb_png.h"
#include "eval/training_curves.h"
#include "model_io/run_folder.h"

DEFINE_string(run, "runs/latest", "run folder of flowclas_train, or its log.jsonl");
DEFINE_string(out, "", "the PNG to write; empty: curves.png in the run folder");
DEFINE_int32(width, 1200, "figure width in pixels");
DEFINE_int32(height, 900, "figure height in pixels");

namespace flowclas::apps {
namespace {

const AppInfo kInfo = {"flowclas_curves",
                       "draws a training run's curves (loss terms, learning rate, per-term "
                       "gradient diagnostics) from its log.jsonl as one PNG",
                       {{"input", {"run"}}, {"output", {"out", "width", "height"}}}};

int Run() {
  namespace fs = std::filesystem;
  if (FLAGS_width < 400 || FLAGS_height < 300)
    throw std::invalid_argument("--width and --height must be at least 400 x 300");
  // --run names the folder or its log file: RunFolder::Of takes a file for the folder it sits in.
  const model_io::RunFolder run = model_io::RunFolder::Of(FLAGS_run);
  const std::string log = fs::is_directory(FLAGS_run) ? run.log() : FLAGS_run;
  const std::string out = !FLAGS_out.empty() ? FLAGS_out : run.curves();
  const std::vector<eval::CurvePanel> panels = eval::ReadTrainingCurves(log);
  eval::WriteRgbPng(
      out, eval::RenderTrainingCurves(panels, {.width = FLAGS_width, .height = FLAGS_height}));
  std::cerr << "flowclas_curves: " << panels.size() << " panels from " << log << "\n";
  std::cout << out << "\n";
  return 0;
}

}  // namespace
}  // namespace flowclas::apps

int main(int argc, char** argv) {
  return flowclas::apps::AppMain(argc, argv, flowclas::apps::kInfo, flowclas::apps::Run);
}
