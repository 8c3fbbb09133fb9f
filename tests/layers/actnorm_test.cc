// Actnorm's data-dependent initialisation, its zero-variance fallback and its saved state.
#include "layers/actnorm.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "graph/warning.h"
#include "tests/gradcheck.h"
#include "tests/temp_path.h"

namespace flowclas {
namespace {

using testing::RandomNormal;

TEST(Actnorm, InitGivesZeroMeanUnitStdPerChannel) {
  Tensor<double> x = RandomNormal(Shape{3, 4, 5, 6}, 1);
  for (int64_t i = 0; i < x.numel(); ++i) x[i] = 3.0 + 2.5 * x[i] * (1 + (i / 30) % 4);
  Actnorm<double> a(4);
  EXPECT_FALSE(a.initialised());
  a.InitializeFromData(x);
  EXPECT_TRUE(a.initialised());
  const Tensor<double> y = a.Forward(x).y;
  const int64_t hw = 30, n = 3 * hw;
  for (int64_t c = 0; c < 4; ++c) {
    double s = 0, ss = 0;
    for (int64_t b = 0; b < 3; ++b)
      for (int64_t i = 0; i < hw; ++i) s += y[(b * 4 + c) * hw + i];
    const double mean = s / n;
    for (int64_t b = 0; b < 3; ++b)
      for (int64_t i = 0; i < hw; ++i) ss += std::pow(y[(b * 4 + c) * hw + i] - mean, 2);
    EXPECT_NEAR(mean, 0.0, 1e-12);
    EXPECT_NEAR(std::sqrt(ss / (n - 1)), 1.0, 1e-12);  // unbiased, as torch.std
  }
}

TEST(Actnorm, ConstantChannelGetsTheMeanStdOfTheOthers) {
  Tensor<double> x = RandomNormal(Shape{2, 3, 4, 4}, 2);
  for (int64_t b = 0; b < 2; ++b)
    for (int64_t i = 0; i < 16; ++i) x[(b * 3 + 1) * 16 + i] = 7.0;  // channel 1 constant
  Actnorm<double> a(3);
  std::vector<std::string> warnings;
  SetWarningSink([&](const std::string& line) { warnings.push_back(line); });
  a.InitializeFromData(x);
  SetWarningSink(nullptr);
  ASSERT_EQ(warnings.size(), 1u);  // the fallback is reported, naming the channel
  EXPECT_NE(warnings[0].find("Actnorm: channel 1 is constant"), std::string::npos) << warnings[0];
  const std::vector<Var<double>> p = a.Parameters();  // b, log_s
  const double s0 = std::exp(p[1].value()[0]), s2 = std::exp(p[1].value()[2]);
  EXPECT_NEAR(std::exp(p[1].value()[1]), (s0 + s2) / 2, 1e-12);
  EXPECT_DOUBLE_EQ(p[0].value()[1], 7.0);  // the mean of 32 copies of 7: 224 / 32, exact
  const Tensor<double> y = a.Forward(x).y;
  for (int64_t i = 0; i < y.numel(); ++i) EXPECT_TRUE(std::isfinite(y[i]));
}

TEST(Actnorm, StateSurvivesSaveAndLoad) {
  Actnorm<float> a(5);
  a.InitializeFromData(Cast<float>(RandomNormal(Shape{2, 5, 3, 3}, 3, 1.0, 2.0)));
  Archive archive;
  a.Save(&archive, "flow.0.actnorm");
  const std::string path = ::flowclas::testing::UniqueTempPath("actnorm.bin");
  archive.Save(path);
  Actnorm<float> b(5);
  b.Load(Archive::Load(path), "flow.0.actnorm");
  EXPECT_TRUE(b.initialised());
  for (size_t i = 0; i < 2; ++i)
    for (int64_t c = 0; c < 5; ++c)  // bit equality: save/load copies the values
      EXPECT_EQ(a.Parameters()[i].value()[c], b.Parameters()[i].value()[c]);
}

TEST(Actnorm, LoadRefusesAnotherWidthAndChangesNothing) {
  Actnorm<float> wide(6), narrow(5);
  narrow.InitializeFromData(Cast<float>(RandomNormal(Shape{2, 5, 3, 3}, 4)));
  const float before = narrow.Parameters()[0].value()[0];
  Archive archive;
  wide.Save(&archive);
  EXPECT_THROW(narrow.Load(archive), ArchiveError);
  EXPECT_EQ(narrow.Parameters()[0].value()[0], before);  // untouched: no arithmetic ran
  EXPECT_TRUE(narrow.initialised());
}

TEST(Actnorm, InitRejectsWrongChannelCount) {
  Actnorm<double> a(4);
  EXPECT_THROW(a.InitializeFromData(Tensor<double>(Shape{1, 3, 2, 2})), std::invalid_argument);
}

}  // namespace
}  // namespace flowclas
