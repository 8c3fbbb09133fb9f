#include "eval/metrics_report.h"

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>

#include "tests/eval/eval_test_util.h"

namespace flowclas::eval {
namespace {

std::vector<DatasetMetrics> Rows() {
  PixelMetrics a;
  a.mode = "exact";
  a.counts = {120, 9000, 30};
  a.auprc = 0.888;
  a.ap = 0.8871;
  a.fpr95 = 0.007;
  a.auroc = 0.9961;
  a.best_f1 = 0.831;
  a.f1_threshold = 0.912f;
  a.num_points = 5000;
  PixelMetrics b;
  b.mode = "binned";
  b.counts = {0, 500, 3};
  b.problem = "undefined: the evaluated pixels hold no anomaly (label 1) pixel";
  b.note = "2 of 4 images had scores outside [0, 1] and were sigmoid-mapped";
  return {{"fs_static", a}, {"allo_empty", b}};
}

TEST(MetricsReport, MarkdownTableWithUndefinedRowAndNotes) {
  const std::string md = MetricsMarkdown(Rows());
  EXPECT_NE(md.find("| Dataset "), std::string::npos) << md;
  EXPECT_NE(md.find("| fs_static  | exact  | 88.80 | 88.71 |  0.70 | 99.61 | 83.10 (0.912) |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| allo_empty | binned |     — |"), std::string::npos) << md;
  EXPECT_NE(md.find("- allo_empty: undefined: the evaluated pixels hold no anomaly"),
            std::string::npos);
  EXPECT_NE(md.find("- allo_empty: 2 of 4 images"), std::string::npos);
  EXPECT_NE(md.find("9000"), std::string::npos);
}

TEST(MetricsReport, JsonKeepsFullPrecisionAndNulls) {
  const nlohmann::json j = MetricsJson(Rows());
  ASSERT_EQ(j["datasets"].size(), 2u);
  const auto& a = j["datasets"][0];
  EXPECT_EQ(a["dataset"], "fs_static");
  EXPECT_DOUBLE_EQ(a["auprc"].get<double>(), 0.888);  // the value it was given, copied
  EXPECT_EQ(a["pixels"]["inlier"], 9000);
  EXPECT_EQ(a["pixels"]["void"], 30);
  EXPECT_TRUE(a["defined"].get<bool>());
  const auto& b = j["datasets"][1];
  EXPECT_TRUE(b["auprc"].is_null());
  EXPECT_FALSE(b["defined"].get<bool>());
  EXPECT_EQ(b["mode"], "binned");
}

TEST(MetricsReport, WritesBothFiles) {
  const std::string dir = testing::FreshDir("report");
  WriteMetricsReport(dir + "/run/metrics.md", dir + "/run/metrics.json", Rows());
  std::ifstream md(dir + "/run/metrics.md");
  const std::string text((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, MetricsMarkdown(Rows()));
  std::ifstream js(dir + "/run/metrics.json");
  EXPECT_EQ(nlohmann::json::parse(js), MetricsJson(Rows()));
  EXPECT_FALSE(std::filesystem::exists(dir + "/run/metrics.md.tmp"));
}

}  // namespace
}  // namespace flowclas::eval
