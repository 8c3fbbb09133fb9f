// L_ml: PyTorch's values and gradients (official log-det share and exact masked NLL), the label
// downsampling torch does, gradchecks, and the empty / outlier-pixel cases.
#include "losses/masked_nll.h"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/gradcheck.h"
#include "tests/json_fixtures.h"

namespace flowclas {
namespace {

using testing::AllClose;
using testing::GradCheck;
using testing::LabelsOf;
using testing::JsonFixture;
using testing::RandomNormal;
using testing::ShapeOf;
using testing::TensorOf;

template <typename T>
void ExpectMatchesTorch(const char* name, NllLogDet mode, double tol) {
  const auto& fx = JsonFixture("losses.json")[name];
  const Shape grid = ShapeOf(fx["grid_shape"]);
  const Tensor<uint8_t> labels = LabelsOf(fx["labels"], ShapeOf(fx["label_shape"]));
  Var<T> log_pz(TensorOf<T>(fx["log_pz"], grid), true), logdet(TensorOf<T>(fx["logdet"], grid), true);
  const NllResult<Var<T>> r =
      MaskedNll(log_pz, logdet, labels, fx["channels"].get<int64_t>(), {.logdet = mode});
  EXPECT_NEAR(r.loss.value()[0], fx["loss"].get<double>(), tol * std::abs(fx["loss"].get<double>()));
  EXPECT_NEAR(r.nats_per_dim, fx["nats_per_dim"].get<double>(),
              tol * std::abs(fx["nats_per_dim"].get<double>()));
  Backward(r.loss);
  EXPECT_TRUE(AllClose(log_pz.grad(), fx["grad_log_pz"], tol));
  EXPECT_TRUE(AllClose(logdet.grad(), fx["grad_logdet"], tol));
}

TEST(MaskedNll, OfficialMatchesTorch) {
  ExpectMatchesTorch<double>("nll_official", NllLogDet::kOfficial, 1e-12);
  ExpectMatchesTorch<float>("nll_official", NllLogDet::kOfficial, 1e-6);
}

TEST(MaskedNll, ExactMaskedMatchesTorch) {
  ExpectMatchesTorch<double>("nll_exact", NllLogDet::kExactMasked, 1e-12);
  ExpectMatchesTorch<float>("nll_exact", NllLogDet::kExactMasked, 1e-6);
}

TEST(MaskedNll, DownsamplesLabelsAsTorchNearestModes) {
  const auto& fx = JsonFixture("losses.json")["nll_official"];
  const Shape g = ShapeOf(fx["grid_shape"]);
  const Tensor<uint8_t> labels = LabelsOf(fx["labels"], ShapeOf(fx["label_shape"]));
  const Tensor<uint8_t> centre = DownsampleLabels(labels, g[2], g[3], NearestMode::kNearestExact);
  const Tensor<uint8_t> top_left = DownsampleLabels(labels, g[2], g[3], NearestMode::kNearest);
  const std::vector<int> ce = fx["labels_nearest_exact"].get<std::vector<int>>();
  const std::vector<int> tl = fx["labels_nearest"].get<std::vector<int>>();
  int differ = 0;
  for (int64_t i = 0; i < centre.numel(); ++i) {
    EXPECT_EQ(centre[i], ce[i]) << i;
    EXPECT_EQ(top_left[i], tl[i]) << i;
    differ += ce[i] != tl[i];
  }
  EXPECT_GT(differ, 0) << "the fixture should tell the two modes apart";
}

TEST(MaskedNll, PassesGradcheckBothModes) {
  Tensor<uint8_t> labels(Shape{2, 2, 3}, std::vector<uint8_t>{0, 254, 3, 255, 1, 1,  //
                                                              254, 254, 2, 0, 255, 7});
  const Tensor<double> log_pz = RandomNormal(Shape{2, 1, 2, 3}, 1), logdet = RandomNormal(Shape{2, 1, 2, 3}, 2);
  for (auto mode : {NllLogDet::kOfficial, NllLogDet::kExactMasked})
    for (auto pixels : {NllPixels::kInliers, NllPixels::kOutliers}) {
      const auto f = [&](const auto& in) {
        return MaskedNll(in[0], in[1], labels, 4, {.logdet = mode, .pixels = pixels}).loss;
      };
      EXPECT_TRUE(GradCheck(f, {log_pz, logdet}));
    }
}

TEST(MaskedNll, OfficialAndExactAgreeOnAConstantLogDetAndSelectThePixels) {
  // Constant per-pixel log-det: n_b/n_pix * sum_p ld = sum over the selected pixels of ld.
  Tensor<uint8_t> labels(Shape{1, 2, 2}, std::vector<uint8_t>{0, 254, 255, 5});
  Tensor<double> log_pz(Shape{1, 1, 2, 2}, std::vector<double>{-1, -2, -3, -4});
  Tensor<double> logdet(Shape{1, 1, 2, 2}, 0.5);
  const auto official = MaskedNll(log_pz, logdet, labels, 2, {.logdet = NllLogDet::kOfficial});
  const auto exact = MaskedNll(log_pz, logdet, labels, 2, {.logdet = NllLogDet::kExactMasked});
  EXPECT_NEAR(official.loss[0], -(-1 - 4 + 2 * 0.5), 1e-15);
  EXPECT_NEAR(exact.loss[0], official.loss[0], 1e-15);
  EXPECT_EQ(official.selected_pixels, 2);
  EXPECT_NEAR(official.nats_per_dim, official.loss[0] / (2 * 2), 1e-15);
  const auto outliers = MaskedNll(log_pz, logdet, labels, 2, {.pixels = NllPixels::kOutliers});
  EXPECT_NEAR(outliers.loss[0], -(-2 + 0.25 * 4 * 0.5), 1e-15);
  EXPECT_EQ(outliers.selected_pixels, 1);
}

TEST(MaskedNll, NoInlierPixelGivesZeroLossAndNaNPerDim) {
  Tensor<uint8_t> labels(Shape{1, 1, 2}, std::vector<uint8_t>{254, 255});
  const auto r = MaskedNll(RandomNormal(Shape{1, 1, 1, 2}, 3), RandomNormal(Shape{1, 1, 1, 2}, 4),
                           labels, 3);
  EXPECT_EQ(r.loss[0], 0.0);
  EXPECT_EQ(r.selected_pixels, 0);
  EXPECT_TRUE(std::isnan(r.nats_per_dim));
}

TEST(MaskedNll, RejectsInconsistentShapes) {
  Tensor<uint8_t> labels(Shape{2, 4, 4});
  EXPECT_THROW(MaskedNll(RandomNormal(Shape{1, 1, 2, 2}, 1), RandomNormal(Shape{1, 1, 2, 2}, 2), labels, 3),
               std::invalid_argument);
  EXPECT_THROW(MaskedNll(RandomNormal(Shape{2, 1, 2, 2}, 1), RandomNormal(Shape{2, 1, 2, 3}, 2), labels, 3),
               std::invalid_argument);
}

}  // namespace
}  // namespace flowclas
