// The composed model: the paper configuration's parameter count, weight-decay groups, the
// identity start of the flow, anomaly scores (one pass for score and log-likelihood) and a
// save/load round trip.
#include "layers/flowclas_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "tests/gradcheck.h"

namespace flowclas {
namespace {

using testing::RandomNormal;

bool SameBits(const Tensor<float>& a, const Tensor<float>& b) {
  return a.shape() == b.shape() &&
         std::memcmp(a.data(), b.data(), static_cast<size_t>(a.numel()) * sizeof(float)) == 0;
}

TEST(FlowClasModel, PaperConfigurationParameterCount) {
  // C = 768, L = 16, residual subnet, C' = 128, K = 19: the PyTorch peer counts 49,606,656 for the
  // flow and 52,370,835 with LayerNorm, base and both heads. The paper reports 49.8M for the flow.
  const FlowClasModel<float> model({.flow = {.channels = 768, .blocks = 16}, .num_classes = 19});
  EXPECT_EQ(model.flow().NumParameters(), 49606656);
  EXPECT_EQ(model.NumParameters(), 52370835);
  std::cout << "[ params   ] flow " << model.flow().NumParameters() << ", whole model "
            << model.NumParameters() << " (C = 768, L = 16, K = 19)\n";
}

TEST(FlowClasModel, WeightDecayOnlyOnHeadWeightsAndTheBase) {
  const FlowClasModel<float> model({.flow = {.channels = 8, .blocks = 2}, .projection_channels = 4, .num_classes = 3});
  const std::vector<Var<float>> decayed = model.DecayedParameters();
  // mu, log_sigma, proj conv weight, seg conv1 weight, seg conv2 weight
  ASSERT_EQ(decayed.size(), 5u);
  EXPECT_EQ(decayed[0].name(), "mu");
  EXPECT_EQ(decayed[1].name(), "log_sigma");
  for (size_t i = 2; i < 5; ++i) EXPECT_EQ(decayed[i].name(), "weight");
  EXPECT_EQ(decayed.size() + model.UndecayedParameters().size(), model.Parameters().size());
}

TEST(FlowClasModel, HeadParametersAreTheProjectionAndSegmentationHeads) {
  const FlowClasModel<float> bare(
      {.flow = {.channels = 8, .blocks = 2}, .projection_channels = 0, .num_classes = 0});
  EXPECT_TRUE(bare.HeadParameters().empty());
  const FlowClasModel<float> model(
      {.flow = {.channels = 8, .blocks = 2}, .projection_channels = 4, .num_classes = 3});
  int64_t head_scalars = 0;
  for (const Var<float>& p : model.HeadParameters()) head_scalars += p.numel();
  EXPECT_EQ(head_scalars, model.NumParameters() - bare.NumParameters());
  EXPECT_EQ(model.HeadParameters().size(),
            2u + 6u);  // conv w, b; conv w, b, BN gamma, beta, conv w, b
}

TEST(FlowClasModel, FlowStartsAsTheIdentityAfterLayerNormAndActnorm) {
  FlowClasModel<double> model({.flow = {.channels = 6, .blocks = 3}, .projection_channels = 0, .num_classes = 0});
  const Tensor<double> f = RandomNormal(Shape{2, 6, 4, 5}, 5, 0.5, 3.0);
  model.InitializeFromData(f);
  EXPECT_TRUE(model.initialised());
  const ModelOutput<Var<double>> out = model.Forward(Var<double>(f));
  // Zero-initialised couplings: the flow is Actnorm + permutations, logdet = -sum log_s of each.
  double expected = 0;
  const std::vector<std::string> names = model.ParameterNames();
  const std::vector<Var<double>> params = model.Parameters();
  for (size_t k = 0; k < names.size(); ++k)
    if (names[k].size() > 6 && names[k].compare(names[k].size() - 6, 6, ".log_s") == 0)
      for (int64_t c = 0; c < params[k].numel(); ++c) expected -= params[k].value()[c];
  for (int64_t i = 0; i < out.logdet.numel(); ++i)
    EXPECT_NEAR(out.logdet.value()[i], expected, 1e-10);
}

TEST(FlowClasModel, WithoutInputNormTheFlowStandardisesTheFeaturesThemselves) {
  const FlowClasModelOptions ln = {
      .flow = {.channels = 6, .blocks = 2}, .projection_channels = 0, .num_classes = 0};
  FlowClasModelOptions none = ln;
  none.input_norm = InputNorm::kNone;
  FlowClasModel<double> model(none);
  EXPECT_EQ(FlowClasModel<double>(ln).NumParameters() - model.NumParameters(),
            2 * 6);  // gamma, beta
  for (const std::string& name : model.ParameterNames())
    EXPECT_NE(name.rfind("norm.", 0), 0u) << name;
  // Per-pixel offsets across channels, which a LayerNorm would take away.
  Tensor<double> f = RandomNormal(Shape{2, 6, 4, 5}, 11, 0.5, 3.0);
  for (int64_t n = 0; n < 2; ++n)
    for (int64_t y = 0; y < 4; ++y)
      for (int64_t x = 0; x < 5; ++x)
        for (int64_t c = 0; c < 6; ++c) f.at(n, c, y, x) += 2.0 * (y - x);
  model.InitializeFromData(f);
  // Zero-initialised couplings: z is f standardised per channel (Actnorm), permuted.
  const Tensor<double> z = model.Forward(Var<double>(f)).z.value();
  for (int64_t c = 0; c < 6; ++c) {
    double sum = 0, sq = 0;
    for (int64_t n = 0; n < 2; ++n)
      for (int64_t i = 0; i < 20; ++i) {
        const double v = z.data()[(n * 6 + c) * 20 + i];
        sum += v;
        sq += v * v;
      }
    EXPECT_NEAR(sum / 40, 0, 1e-9);
    EXPECT_NEAR(sq / 39, 1, 1e-9);  // Actnorm's init divides by the unbiased std
  }
  // ... and the offsets are still there: the pixel mean over channels follows y - x.
  double mean_00 = 0, mean_03 = 0;
  for (int64_t c = 0; c < 6; ++c) mean_00 += z.at(0, c, 0, 0) / 6, mean_03 += z.at(0, c, 0, 3) / 6;
  EXPECT_GT(mean_00 - mean_03, 1.0);
}

TEST(FlowClasModel, AnomalyScoreFormulas) {
  FlowClasModel<double> model({.flow = {.channels = 4, .blocks = 1}, .projection_channels = 0, .num_classes = 0});
  const Tensor<double> f = RandomNormal(Shape{1, 4, 3, 3}, 6);
  model.InitializeFromData(f);
  const Tensor<double> official = model.AnomalyScore(f, 3, 3, ScoreFormula::kOfficial);
  const Tensor<double> paper = model.AnomalyScore(f, 3, 3, ScoreFormula::kPaper);
  const Tensor<double> ll = model.LogLikelihood(f);
  ASSERT_EQ(official.shape(), (Shape{1, 1, 3, 3}));
  for (int64_t i = 0; i < 9; ++i) {
    // Same resolution: no interpolation. Paper: 1 - exp(log p / C). Official drops the 2 pi term.
    EXPECT_NEAR(paper[i], 1 - std::exp(ll[i] / 4), 1e-12);
    EXPECT_NEAR(official[i], 1 - std::exp(ll[i] / 4 + 0.5 * std::log(2 * M_PI)), 1e-12);
    EXPECT_LT(official[i], paper[i]);
  }
  const Tensor<double> up = model.AnomalyScore(f, 24, 24);
  EXPECT_EQ(up.shape(), (Shape{1, 1, 24, 24}));
}

TEST(FlowClasModel, DensityScoreIsTheExactLogLikelihoodPerDimension) {
  FlowClasModel<double> model(
      {.flow = {.channels = 4, .blocks = 2}, .projection_channels = 0, .num_classes = 0});
  const Tensor<double> f = RandomNormal(Shape{1, 4, 3, 3}, 9);
  model.InitializeFromData(f);
  // Move every parameter off its initial value, so that the couplings' log-det varies per pixel.
  testing::PerturbParameters(model.Parameters(), 20, 0.2);
  const Tensor<double> density = model.AnomalyScore(f, 3, 3, ScoreFormula::kDensity);
  const Tensor<double> paper = model.AnomalyScore(f, 3, 3, ScoreFormula::kPaper);
  const Tensor<double> ll = model.LogLikelihood(f);
  const Tensor<double> logdet = model.Forward(Var<double>(f)).logdet.value();
  double spread = 0;
  for (int64_t i = 0; i < 9; ++i) {
    EXPECT_NEAR(density[i], 1 - std::exp((ll[i] + logdet[i]) / 4), 1e-12);
    spread = std::max(spread, std::abs(logdet[i] - logdet[0]));
    // The paper's score is the same without the log-det.
    EXPECT_NEAR(std::log(1 - density[i]) - std::log(1 - paper[i]), logdet[i] / 4, 1e-10);
  }
  EXPECT_GT(spread, 1e-3);  // the test would not see a constant log-det being dropped
}

TEST(FlowClasModel, EvaluateGivesTheTwoCallsResultsBitForBit) {
  // Bit equality, not closeness: Evaluate runs the input norm and the flow once where
  // AnomalyScore and LogLikelihood run them once each, on the same features with the same
  // parameters. The kernels are deterministic (graph/parallel.h: the same bits however the work
  // is chunked), so each pass gives the same z and log-det bits, and the score and log p_Z are
  // then computed from them by the same code. Float, as scoring runs; upsampled, both norms, a
  // batch of two, and parameters off their initial values so that every term varies per cell.
  for (InputNorm norm : {InputNorm::kLayerNorm, InputNorm::kNone}) {
    FlowClasModel<float> model({.flow = {.channels = 6, .blocks = 2},
                                .projection_channels = 0,
                                .num_classes = 0,
                                .input_norm = norm});
    const Tensor<float> f = Cast<float>(RandomNormal(Shape{2, 6, 5, 7}, 11, 0.3, 2.0));
    model.InitializeFromData(f);
    testing::PerturbParameters(model.Parameters(), 12, 0.2);
    for (ScoreFormula formula :
         {ScoreFormula::kOfficial, ScoreFormula::kPaper, ScoreFormula::kDensity}) {
      const Evaluation<float> e = model.Evaluate(f, 40, 56, formula);
      const std::string tag = std::string(NameOf(norm)) + ", " + NameOf(formula);
      EXPECT_EQ(e.score.shape(), (Shape{2, 1, 40, 56})) << tag;
      EXPECT_TRUE(SameBits(e.score, model.AnomalyScore(f, 40, 56, formula))) << tag;
      EXPECT_TRUE(SameBits(e.log_likelihood, model.LogLikelihood(f))) << tag;
    }
  }
}

TEST(FlowClasModel, SaveLoadRoundTripAndWrongConfigurationRefused) {
  FlowClasModel<float> a({.flow = {.channels = 6, .blocks = 2, .seed = 1}, .projection_channels = 4, .num_classes = 3});
  a.InitializeFromData(Cast<float>(RandomNormal(Shape{2, 6, 4, 4}, 7)));
  Archive archive;
  a.Save(&archive);
  FlowClasModel<float> b({.flow = {.channels = 6, .blocks = 2, .seed = 2}, .projection_channels = 4, .num_classes = 3});
  b.Load(archive);
  const Tensor<float> f = Cast<float>(RandomNormal(Shape{1, 6, 4, 4}, 8));
  const Tensor<float> sa = a.AnomalyScore(f, 4, 4), sb = b.AnomalyScore(f, 4, 4);
  // Bit equality: the load copies every parameter bit, then it is one computation on one input
  // in one process; every buffer is 64-byte aligned (graph/aligned_buffer.h), so the two models'
  // heap placement does not enter.
  for (int64_t i = 0; i < sa.numel(); ++i) EXPECT_EQ(sa[i], sb[i]);
  FlowClasModel<float> other({.flow = {.channels = 6, .blocks = 3}, .projection_channels = 4, .num_classes = 3});
  EXPECT_THROW(other.Load(archive), ArchiveError);
}

TEST(FlowClasModel, WrongFeatureShapeIsAClearError) {
  const FlowClasModel<float> model({.flow = {.channels = 8, .blocks = 1}});
  try {
    model.Forward(Var<float>(Tensor<float>(Shape{1, 6, 4, 4})));
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("B x 8 x H x W"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace flowclas
