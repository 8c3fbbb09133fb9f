#include "eval/plot_canvas.h"

#include <gtest/gtest.h>

#include <stdexcept>

namespace flowclas::eval {
namespace {

TEST(PlotCanvas, TickLabelsUseTheDecimalsTheSpacingNeeds) {
  EXPECT_EQ(TickLabel(0.4, 0.2), "0.4");
  EXPECT_EQ(TickLabel(1.0, 0.2), "1.0");
  EXPECT_EQ(TickLabel(10, 5), "10");
  EXPECT_EQ(TickLabel(0.05, 0.025), "0.050");
  EXPECT_EQ(TickLabel(-1e-17, 0.2), "0.0");
}

TEST(PlotCanvas, LargeTickLabelsShareTheSpacingsPowerOfTen) {
  // An L_ml axis with a spike: 0 .. 2.5e8 in steps of 5e7.
  EXPECT_EQ(TickLabel(0, 5e7), "0");
  EXPECT_EQ(TickLabel(5e7, 5e7), "5e7");
  EXPECT_EQ(TickLabel(2.5e8, 5e7), "25e7");
  EXPECT_EQ(TickLabel(-5e7, 5e7), "-5e7");
  EXPECT_EQ(TickLabel(5e5, 2.5e5), "5.0e5");
  EXPECT_EQ(TickLabel(90000, 10000), "90000");  // below 1e5: plain digits
}

TEST(PlotCanvas, PaletteHasSevenDistinctColoursThenRepeats) {
  EXPECT_EQ(PlotColor(0), kPlotBlue);
  EXPECT_EQ(PlotColor(4), kPlotGray);
  EXPECT_EQ(PlotColor(6), kPlotBrown);
  EXPECT_EQ(PlotColor(7), kPlotBlue);
  for (size_t i = 0; i < 7; ++i)
    for (size_t j = i + 1; j < 7; ++j) EXPECT_NE(PlotColor(i), PlotColor(j)) << i << " " << j;
}

TEST(PlotCanvas, LegendScaleShrinksTheLegendBox) {
  // The pixels the legend changes, at a frame's legend scale.
  auto legend_pixels = [](double scale) {
    PlotFrame frame;
    frame.legend_scale = scale;
    PlotCanvas without(frame), with(frame);
    with.Legend({{"first series", kPlotBlue}, {"second", kPlotRed}}, LegendCorner::kTopLeft);
    cv::Mat diff;
    cv::absdiff(with.image(), without.image(), diff);
    return cv::countNonZero(diff.reshape(1) > 0);
  };
  const int full = legend_pixels(1.0), small = legend_pixels(0.5);
  EXPECT_GT(small, 0);
  EXPECT_LT(small, full / 2);
}

TEST(PlotCanvas, DataCoordinatesMapIntoThePlotArea) {
  PlotFrame frame;
  frame.title = "t";
  PlotCanvas canvas(frame);
  const cv::Point2d lo = canvas.ToPixel(0, 0);
  const cv::Point2d hi = canvas.ToPixel(1, 1);
  EXPECT_LT(lo.x, hi.x);
  EXPECT_GT(lo.y, hi.y);  // y grows upwards
  EXPECT_GT(lo.x, 0);
  EXPECT_LT(hi.x, frame.width);
  // A thick line across the middle shows up in its colour; nothing is drawn outside the area.
  canvas.Polyline({{-1, 0.5}, {2, 0.5}}, kPlotRed, 3);
  const cv::Point mid(static_cast<int>(canvas.ToPixel(0.5, 0.5).x),
                      static_cast<int>(canvas.ToPixel(0.5, 0.5).y));
  EXPECT_EQ(canvas.image().at<cv::Vec3b>(mid), cv::Vec3b(214, 39, 40));
  EXPECT_EQ(canvas.image().at<cv::Vec3b>(mid.y, 2), cv::Vec3b(255, 255, 255));
  PlotFrame tiny;
  tiny.width = 100;
  EXPECT_THROW(PlotCanvas{tiny}, std::invalid_argument);
}

}  // namespace
}  // namespace flowclas::eval
