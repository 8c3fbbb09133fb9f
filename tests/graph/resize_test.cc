// Bilinear and nearest resizing: PyTorch golden values (tests/reference/make_resize_fixtures.py),
// gradchecks, float vs double, integer label maps, shape errors.
#include "graph/ops/resize.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "tests/gradcheck.h"
#include "tests/graph/thread_count.h"
#include "tests/test_data.h"

namespace flowclas {
namespace {

using testing::FloatMatchesDouble;
using testing::GradCheck;
using testing::RandomNormal;

// tests/reference/fixtures/resize.txt: one array per line, "<key> <count> <values...>".
const std::map<std::string, std::vector<double>>& Fixture() {
  static const auto* arrays = [] {
    auto* out = new std::map<std::string, std::vector<double>>;
    std::ifstream in(testing::FixtureDir() + "/resize.txt");
    std::string line;
    while (std::getline(in, line)) {
      std::istringstream s(line);
      std::string key;
      size_t n = 0;
      s >> key >> n;
      std::vector<double> v(n);
      for (double& e : v) s >> e;
      if (s.fail()) ADD_FAILURE() << "malformed fixture line for " << key;
      (*out)[key] = std::move(v);
    }
    return out;
  }();
  return *arrays;
}

const std::vector<double>& Array(const std::string& key) {
  static const std::vector<double> kEmpty;
  const auto& f = Fixture();
  const auto it = f.find(key);
  if (it == f.end()) {
    ADD_FAILURE() << "fixture resize.txt has no array " << key << " (" << f.size()
                  << " arrays read)";
    return kEmpty;
  }
  return it->second;
}

Tensor<double> FixtureTensor(const std::string& key, const Shape& shape) {
  return Tensor<double>(shape, Array(key));
}

const std::vector<std::pair<int64_t, int64_t>> kSizes{{7, 8},  {2, 3}, {5, 2},  {3, 5},
                                                      {6, 10}, {1, 1}, {24, 40}};

// Forward values and d <g, y> / dx against torch for one mode and output size.
void ExpectMatchesTorch(const std::string& mode, int64_t h, int64_t w) {
  SCOPED_TRACE(mode + " to " + std::to_string(h) + " x " + std::to_string(w));
  const std::string key = mode + "_" + std::to_string(h) + "x" + std::to_string(w);
  const Shape out_shape{1, 2, h, w};
  const Var<double> x = Var<double>::Parameter(FixtureTensor("input", Shape{1, 2, 3, 5}));
  const Var<double> y =
      mode == "bilinear"
          ? ResizeBilinear(x, h, w)
          : ResizeNearest(x, h, w,
                          mode == "nearest" ? NearestMode::kNearest : NearestMode::kNearestExact);
  ASSERT_EQ(y.shape(), out_shape);
  const Tensor<double> y_torch = FixtureTensor(key + "_y", out_shape);
  for (int64_t i = 0; i < y_torch.numel(); ++i) ASSERT_NEAR(y.value()[i], y_torch[i], 1e-13) << i;
  Backward(y, FixtureTensor("g_" + std::to_string(h) + "x" + std::to_string(w), out_shape));
  const Tensor<double> gx_torch = FixtureTensor(key + "_gx", x.shape());
  for (int64_t i = 0; i < gx_torch.numel(); ++i) ASSERT_NEAR(x.grad()[i], gx_torch[i], 1e-12) << i;
}

TEST(Resize, BilinearMatchesTorch) {
  for (const auto& [h, w] : kSizes) ExpectMatchesTorch("bilinear", h, w);
}

TEST(Resize, NearestMatchesTorch) {
  for (const auto& [h, w] : kSizes) {
    if (h == 24) continue;  // the 8x case is in the fixture for bilinear only
    ExpectMatchesTorch("nearest", h, w);
    ExpectMatchesTorch("nearest-exact", h, w);
  }
}

TEST(Resize, NearestIndicesMatchTorch) {
  // Every axis table in the fixture: all in, out in 1..24 and the pipeline's real sizes.
  int checked = 0;
  for (const auto& [key, values] : Fixture()) {
    for (const auto& [prefix, mode] :
         {std::pair<std::string, NearestMode>{"idx_nearest_", NearestMode::kNearest},
          {"idx_nearest-exact_", NearestMode::kNearestExact}}) {
      if (key.rfind(prefix, 0) != 0) continue;
      int64_t in = 0, out = 0;
      char sep = 0;
      std::istringstream(key.substr(prefix.size())) >> in >> sep >> out;
      const std::vector<int64_t> idx = NearestIndices(in, out, mode);
      ASSERT_EQ(idx.size(), values.size()) << key;
      for (size_t o = 0; o < idx.size(); ++o)
        ASSERT_EQ(idx[o], static_cast<int64_t>(values[o])) << key << " at " << o;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 2 * (24 * 24 + 13));
}

TEST(Resize, LabelMapsMatchTorch) {
  const std::vector<double>& raw = Array("labels");
  ASSERT_EQ(raw.size(), 99u);
  // A B x H x W uint8 map (rank 3) resizes its last two dimensions.
  Tensor<uint8_t> labels(Shape{1, 9, 11});
  for (int64_t i = 0; i < labels.numel(); ++i) labels[i] = static_cast<uint8_t>(raw[i]);
  for (const auto& [name, mode] :
       {std::pair<std::string, NearestMode>{"nearest", NearestMode::kNearest},
        {"nearest-exact", NearestMode::kNearestExact}}) {
    const Tensor<uint8_t> y = ResizeNearest(labels, 4, 5, mode);
    ASSERT_EQ(y.shape(), (Shape{1, 4, 5}));
    const std::vector<double>& expected = Array("labels_" + name + "_4x5");
    ASSERT_EQ(expected.size(), 20u);
    for (int64_t i = 0; i < 20; ++i) EXPECT_EQ(y[i], expected[i]) << name << " at " << i;
  }
  Tensor<int32_t> ids(Shape{2, 2}, std::vector<int32_t>{3, 254, 255, 7});
  const Tensor<int32_t> up = ResizeNearest(ids, 4, 4);
  EXPECT_EQ(up.at(0, 0, 1, 1), 3);
  EXPECT_EQ(up.at(0, 0, 0, 3), 254);
  EXPECT_EQ(up.at(0, 0, 3, 0), 255);
}

TEST(Resize, BilinearTapsOfTheScoreUpsampling) {
  // 8x, align_corners = false: src = (o + 0.5) / 8 - 0.5, clamped at 0 and at the last pixel.
  const LinearTaps t = BilinearTaps(32, 256);
  EXPECT_EQ(t.i0[0], 0);
  EXPECT_EQ(t.w1[0], 0.0);  // src < 0 is clamped to 0
  EXPECT_EQ(t.i0[4], 0);
  EXPECT_DOUBLE_EQ(t.w1[4], 0.0625);  // src = 4.5 / 8 - 0.5, dyadic: exact
  EXPECT_EQ(t.i0[255], 31);
  EXPECT_EQ(t.i1[255], 31);  // the last pixel has no right neighbour
  // (1 - w1) + w1: two roundings of at most half an ulp of 1 each, within DOUBLE_EQ's 4 ulps.
  for (int64_t o = 0; o < 256; ++o) EXPECT_DOUBLE_EQ(t.w0[o] + t.w1[o], 1.0);
}

TEST(Resize, LeadingDimensionsAreCarried) {
  const Tensor<double> x = RandomNormal(Shape{2, 3, 4, 5}, 1);
  const Tensor<double> y4 = ResizeBilinear(x, 7, 3);
  const Tensor<double> y2 = ResizeBilinear(x.Reshaped(Shape{6, 4, 5}), 7, 3);
  const Tensor<double> plane = ResizeBilinear(
      Tensor<double>(Shape{4, 5}, std::vector<double>(x.data() + 20 * 4, x.data() + 20 * 5)), 7, 3);
  ASSERT_EQ(y4.shape(), (Shape{2, 3, 7, 3}));
  ASSERT_EQ(y2.shape(), (Shape{6, 7, 3}));
  // Bit equality on every CPU: every plane goes through the same per-plane loop with the same
  // taps, and each output entry is w0 a + w1 b of its own two inputs (no sum across entries), so
  // neither the leading dimensions nor where a plane lies in memory enter its values.
  for (int64_t i = 0; i < y4.numel(); ++i) EXPECT_EQ(y4[i], y2[i]);
  for (int64_t i = 0; i < 21; ++i) EXPECT_EQ(plane[i], y4[4 * 21 + i]);  // plane (1, 1)
}

TEST(Resize, BilinearPassesGradcheck) {
  const Tensor<double> x = RandomNormal(Shape{1, 2, 3, 4}, 2);
  for (const auto& [h, w] :
       std::vector<std::pair<int64_t, int64_t>>{{5, 7}, {2, 3}, {1, 1}, {4, 2}}) {
    SCOPED_TRACE(std::to_string(h) + " x " + std::to_string(w));
    auto f = [h = h, w = w](const auto& in) { return ResizeBilinear(in[0], h, w); };
    EXPECT_TRUE(GradCheck(f, {x}));
    EXPECT_TRUE(FloatMatchesDouble(f, {x}));
  }
  // A batch of two images, upsampled by 3 (larger than the full-Jacobian check: adjoint + FD).
  const Tensor<double> b = RandomNormal(Shape{2, 1, 3, 3}, 3);
  auto up = [](const auto& in) { return ResizeBilinear(in[0], 9, 9); };
  EXPECT_TRUE(GradCheck(up, {b}));
  EXPECT_TRUE(FloatMatchesDouble(up, {b}));
}

TEST(Resize, NearestPassesGradcheck) {
  const Tensor<double> x = RandomNormal(Shape{1, 2, 3, 4}, 4);
  for (NearestMode mode : {NearestMode::kNearest, NearestMode::kNearestExact}) {
    for (const auto& [h, w] : std::vector<std::pair<int64_t, int64_t>>{{5, 7}, {2, 3}, {6, 8}}) {
      SCOPED_TRACE(std::to_string(h) + " x " + std::to_string(w));
      auto f = [h = h, w = w, mode](const auto& in) { return ResizeNearest(in[0], h, w, mode); };
      EXPECT_TRUE(GradCheck(f, {x}));
      EXPECT_TRUE(FloatMatchesDouble(f, {x}));
    }
  }
}

TEST(Resize, ShapeErrorsNameOpAndShape) {
  const Var<float> x(Tensor<float>(Shape{2, 3, 4, 4}));
  for (const auto& [h, w] : std::vector<std::pair<int64_t, int64_t>>{{0, 4}, {4, -1}}) {
    try {
      ResizeBilinear(x, h, w);
      ADD_FAILURE() << "expected a shape error";
    } catch (const std::invalid_argument& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find("ResizeBilinear"), std::string::npos) << msg;
      EXPECT_NE(msg.find("[2, 3, 4, 4]"), std::string::npos) << msg;
    }
  }
  try {
    ResizeNearest(Tensor<uint8_t>(Shape{16}), 4, 4);
    ADD_FAILURE() << "expected a shape error";
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("ResizeNearest"), std::string::npos) << msg;
    EXPECT_NE(msg.find("[16]"), std::string::npos) << msg;
  }
}

TEST(Resize, SameResultForAnyThreadCount) {
  const Tensor<double> x = RandomNormal(testing::LargeShape(), 13);
  testing::ExpectSameForAnyThreadCount([&] {
    std::vector<Tensor<float>> r = testing::ValueAndGrads(
        {x}, [](const std::vector<Var<float>>& in) { return ResizeBilinear(in[0], 45, 70); });
    for (const Tensor<float>& t :
         testing::ValueAndGrads({x}, [](const std::vector<Var<float>>& in) {
           return ResizeNearest(in[0], 20, 30, NearestMode::kNearestExact);
         }))
      r.push_back(t);
    return r;
  });
}

}  // namespace
}  // namespace flowclas
