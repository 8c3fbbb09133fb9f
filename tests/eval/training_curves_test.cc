// The training-curve figure: a log's records become the panels' series (log10 norms, terms a
// mode lacks left out), a torn or foreign line is an error naming the file and the line, and the
// figure has the size asked for with every panel drawn.
#include "eval/training_curves.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>

#include "eval/plot_canvas.h"
#include "tests/error_of.h"
#include "tests/temp_path.h"

namespace flowclas::eval {
namespace {

std::string WriteLog(const std::string& name, const std::string& text) {
  const std::string path =
      ::flowclas::testing::UniqueTempPath("training_curves_" + name + ".jsonl");
  std::ofstream(path) << text;
  return path;
}

// Three steps of the cl_only mode (L_ce and L_Lovasz logged as 0); step 2 diagnosed.
const char kLog[] =
    R"({"step":0,"loss":3.0,"ml":100.0,"con":2.5,"ce":0,"lovasz":0,"lr":1e-5,"n":40,"grad_norm":10.0})"
    "\n"
    R"({"step":1,"loss":2.0,"ml":90.0,"con":1.5,"ce":0,"lovasz":0,"lr":2e-5,"n":50,"grad_norm":1.0})"
    "\n"
    R"({"step":2,"loss":1.0,"ml":80.0,"con":0.5,"ce":0,"lovasz":0,"lr":3e-5,"n":60,"grad_norm":100.0,)"
    R"("diagnostics":{"grad_norm":{"all":{"ml":0.01,"con":1000.0},"flow":{"ml":0.01,"con":10.0},)"
    R"("heads":{"con":100.0}},"cosine":{"all":{"ml/con":-0.25},"flow":{"ml/con":-0.5}}}})"
    "\n";

TEST(TrainingCurves, RecordsBecomeThePanelsSeries) {
  const std::vector<CurvePanel> panels = ReadTrainingCurves(WriteLog("good", kLog));
  std::map<std::string, const CurvePanel*> by_title;
  for (const CurvePanel& p : panels) by_title[p.title] = &p;
  // No heads cosine in the log; L_ce and L_Lovasz are 0 throughout.
  EXPECT_EQ(panels.size(), 10u);
  EXPECT_EQ(by_title.count("cosine, heads"), 0u);
  const CurvePanel& terms = *by_title.at("L_con, L_ce, L_Lovasz");
  ASSERT_EQ(terms.series.size(), 1u);
  EXPECT_EQ(terms.series[0].label, "con");
  EXPECT_EQ(terms.series[0].points, (std::vector<cv::Point2d>{{0, 2.5}, {1, 1.5}, {2, 0.5}}));
  const CurvePanel& total = *by_title.at("log10 |g|, all");
  ASSERT_EQ(total.series.size(), 3u);  // the step's total, then the terms of step 2
  EXPECT_EQ(total.series[0].label, "total");
  EXPECT_EQ(total.series[0].points, (std::vector<cv::Point2d>{{0, 1}, {1, 0}, {2, 2}}));
  for (const CurveSeries& s : total.series) {
    if (s.label == "con") {
      EXPECT_EQ(s.points, (std::vector<cv::Point2d>{{2, 3}}));
    }
  }
  const CurvePanel& cosine = *by_title.at("cosine, flow");
  ASSERT_EQ(cosine.series.size(), 1u);
  EXPECT_EQ(cosine.series[0].label, "ml/con");
  EXPECT_EQ(cosine.series[0].points, (std::vector<cv::Point2d>{{2, -0.5}}));
  EXPECT_EQ(by_title.at("learning rate")->series[0].points.size(), 3u);
}

TEST(TrainingCurves, AFadedRunGetsThePanelOfItsSegmentationWeightsScale) {
  const std::vector<CurvePanel> plain = ReadTrainingCurves(WriteLog("plain", kLog));
  EXPECT_TRUE(std::none_of(plain.begin(), plain.end(), [](const CurvePanel& p) {
    return p.title == "segmentation weights' scale";
  }));
  const std::vector<CurvePanel> faded = ReadTrainingCurves(WriteLog(
      "faded",
      R"({"step":0,"loss":3.0,"ml":100.0,"con":2.5,"ce":1.0,"lovasz":0.5,"lr":1e-5,"seg_scale":1.0})"
      "\n"
      R"({"step":1,"loss":2.0,"ml":90.0,"con":1.5,"ce":0.9,"lovasz":0.4,"lr":2e-5,"seg_scale":0.0})"
      "\n"));
  const auto panel = std::find_if(faded.begin(), faded.end(), [](const CurvePanel& p) {
    return p.title == "segmentation weights' scale";
  });
  ASSERT_NE(panel, faded.end());
  ASSERT_EQ(panel->series.size(), 1u);
  EXPECT_EQ(panel->series[0].points, (std::vector<cv::Point2d>{{0, 1}, {1, 0}}));
}

TEST(TrainingCurves, TornOrForeignLinesNameTheFileAndLine) {
  std::string path = WriteLog("torn", std::string(kLog).substr(0, std::string(kLog).size() - 40));
  EXPECT_EQ(testing::ErrorOf<std::runtime_error>([&] { ReadTrainingCurves(path); }),
            path +
                ":3: not a JSON object with an integer \"step\" (a torn line, or not a "
                "flowclas_train log?)");
  path = WriteLog("foreign", R"({"step":0,"loss":1})"
                             "\n"
                             R"({"epoch":1})"
                             "\n");
  EXPECT_NE(
      testing::ErrorOf<std::runtime_error>([&] { ReadTrainingCurves(path); }).find(path + ":2: "),
      std::string::npos);
  path = WriteLog("empty", "");
  EXPECT_EQ(testing::ErrorOf<std::runtime_error>([&] { ReadTrainingCurves(path); }),
            path + ": no steps logged");
  EXPECT_EQ(
      testing::ErrorOf<std::runtime_error>([&] { ReadTrainingCurves("/nonexistent/log.jsonl"); }),
      "/nonexistent/log.jsonl: cannot read");
}

TEST(TrainingCurves, FigureHasTheAskedSizeAndEveryPanelDrawn) {
  const std::vector<CurvePanel> panels = ReadTrainingCurves(WriteLog("figure", kLog));
  const cv::Mat figure = RenderTrainingCurves(panels);
  EXPECT_EQ(figure.cols, 1200);
  EXPECT_EQ(figure.rows, 900);
  EXPECT_EQ(figure.type(), CV_8UC3);
  // 10 panels: a 4 x 3 grid of 300 x 300 cells, each with series drawn in the palette's colours.
  for (size_t i = 0; i < panels.size(); ++i) {
    const cv::Mat cell =
        figure(cv::Rect(static_cast<int>(i % 4) * 300, static_cast<int>(i / 4) * 300, 300, 300));
    int coloured = 0;
    for (size_t c = 0; c < 7; ++c) {
      cv::Mat ink;
      cv::inRange(cell, PlotColor(c), PlotColor(c), ink);
      coloured += c == 4 ? 0 : cv::countNonZero(ink);  // gray: also the legend's frame
    }
    EXPECT_GT(coloured, 0) << panels[i].title;  // a single diagnosed step: a dot
  }
  // "log10 |g|, all" (the 6th cell) shows its three series (total, ml, con) in three colours.
  ASSERT_EQ(panels[5].title, "log10 |g|, all");
  const cv::Mat all = figure(cv::Rect(300, 300, 300, 300));
  for (size_t c = 0; c < 3; ++c) {
    cv::Mat ink;
    cv::inRange(all, PlotColor(c), PlotColor(c), ink);
    EXPECT_GT(cv::countNonZero(ink), 0) << "colour " << c;
  }
  // The last cell of the grid stays empty (white).
  EXPECT_EQ(cv::countNonZero(figure(cv::Rect(900, 600, 300, 300)).reshape(1) != 255), 0);
  const cv::Mat small = RenderTrainingCurves(panels, {.width = 800, .height = 600});
  EXPECT_EQ(small.size(), cv::Size(800, 600));
}

}  // namespace
}  // namespace flowclas::eval
