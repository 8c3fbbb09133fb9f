#ifndef FLOWCLAS_TESTS_JSON_FIXTURES_H_
#define FLOWCLAS_TESTS_JSON_FIXTURES_H_

// Reading the committed JSON fixtures (tests/reference/fixtures/*.json, written by the scripts in
// tests/reference/ from PyTorch and scikit-learn) and comparing against them.
//
//   const nlohmann::json& fx = JsonFixture("losses.json");   // parsed once per test binary
//   Tensor<double> x = TensorOf(fx["x"], ShapeOf(fx["shape"]));
//   EXPECT_TRUE(AllClose(ours, fx["y"], 1e-10));

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "graph/archive.h"
#include "graph/tensor.h"
#include "tests/test_data.h"

namespace flowclas::testing {

// The parsed fixture file `name` under tests/reference/fixtures (cached); throws naming a missing
// file.
inline const nlohmann::json& JsonFixture(const std::string& name) {
  static std::map<std::string, nlohmann::json> cache;
  auto it = cache.find(name);
  if (it == cache.end()) {
    const std::string path = FixtureDir() + "/" + name;
    std::ifstream in(path);
    if (!in) throw std::runtime_error("cannot open fixture " + path);
    it = cache.emplace(name, nlohmann::json::parse(in)).first;
  }
  return it->second;
}

inline Shape ShapeOf(const nlohmann::json& dims) {
  std::vector<int64_t> d = dims.get<std::vector<int64_t>>();
  return Shape(d.begin(), d.end());
}

template <typename S = double>
Tensor<S> TensorOf(const nlohmann::json& values, const Shape& shape) {
  const std::vector<double> v = values.get<std::vector<double>>();
  Tensor<S> t(shape);
  for (int64_t i = 0; i < t.numel(); ++i) t[i] = static_cast<S>(v.at(i));
  return t;
}

inline Tensor<uint8_t> LabelsOf(const nlohmann::json& values, const Shape& shape) {
  const std::vector<int> v = values.get<std::vector<int>>();
  Tensor<uint8_t> t(shape);
  for (int64_t i = 0; i < t.numel(); ++i) t[i] = static_cast<uint8_t>(v.at(i));
  return t;
}

inline std::vector<int64_t> IndicesOf(const nlohmann::json& values) {
  return values.get<std::vector<int64_t>>();
}

// A fixture's "params" ({name: {"shape": [...], "values": [...]}}, under the C++ parameter names)
// as an Archive a module loads.
inline Archive ParamArchive(const nlohmann::json& fx) {
  Archive a;
  for (const auto& [name, p] : fx["params"].items())
    a.PutTensor(name, TensorOf(p["values"], ShapeOf(p["shape"])));
  return a;
}

// max_i |actual_i - expected_i| <= tol * max(1, max_i |expected_i|).
template <typename S>
::testing::AssertionResult AllClose(const Tensor<S>& actual, const nlohmann::json& expected,
                                    double tol) {
  const std::vector<double> e = expected.get<std::vector<double>>();
  if (static_cast<int64_t>(e.size()) != actual.numel())
    return ::testing::AssertionFailure() << e.size() << " expected values for " << actual.numel();
  double scale = 1;
  for (double v : e) scale = std::max(scale, std::abs(v));
  for (size_t i = 0; i < e.size(); ++i)
    if (!(std::abs(static_cast<double>(actual[i]) - e[i]) <= tol * scale))
      return ::testing::AssertionFailure() << "entry " << i << ": " << actual[i] << " vs torch "
                                           << e[i] << " (tol " << tol * scale << ")";
  return ::testing::AssertionSuccess();
}

}  // namespace flowclas::testing

#endif  // FLOWCLAS_TESTS_JSON_FIXTURES_H_
