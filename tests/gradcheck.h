#ifndef FLOWCLAS_TESTS_GRADCHECK_H_
#define FLOWCLAS_TESTS_GRADCHECK_H_

// The one gradient check every op, layer and loss test uses.
//
//   EXPECT_TRUE(GradCheck([&](const auto& in) { return Conv2d(in[0], in[1], options); },
//                         {RandomNormal(Shape{1, 3, 5, 5}, 1), RandomNormal(Shape{4, 3, 3, 3}, 2)}));
//
// `f` is written once, generically: it receives a std::vector<X> of its inputs and returns an X,
// for X = Var<double> (taped, to get the hand-written J^T g), Tensor<double> (finite differences),
// Tensor<JetD1> and Tensor<JetD8> (forward-mode jets). Non-differentiable arguments (labels,
// indices, options) are captured by the lambda. With y = f(x) and a random cotangent g it checks:
//
//   (a) adjoint:    <g, J u> (one jet pass per random direction u) == <J^T g, u> (the tape),
//                   relative 1e-10, in `adjoint_directions` directions;
//   (b) Jacobian:   for tiny problems, the full J from chunked jets (8 columns per pass) equals
//                   the rows J^T e_j from one reverse pass per output;
//   (c) numeric:    central differences of <g, f(x)> with step 1e-6 * max(1, |x_i|), on every
//                   entry or a random sample.
// On failure the message is a table: input, index, analytic, numeric, abs and rel error.
// Keep inputs away from kinks (relu at 0, abs at 0) and ties (max, sort).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "graph/scalar.h"
#include "graph/tape.h"
#include "graph/tensor.h"

namespace flowclas::testing {

struct GradCheckOptions {
  int adjoint_directions = 3;
  double adjoint_rtol = 1e-10;
  // The full-Jacobian check runs when the checked inputs and the output are at most this big.
  int64_t jacobian_max_inputs = 96;
  int64_t jacobian_max_outputs = 96;
  double jacobian_rtol = 1e-10;
  double fd_rel_step = 1e-6;
  // Central differences on every entry of an input up to this size, else on a random sample.
  int64_t fd_max_entries = 64;
  double fd_rtol = 1e-6;
  double fd_atol = 1e-8;  // scaled by 1 + sum_j |g_j y_j| (the round-off of <g, f(x)>)
  // Which inputs are differentiated (empty: all). The others are passed as constants.
  std::vector<bool> differentiable;
  uint64_t seed = 7;
};

// A tensor of i.i.d. N(mean, stddev^2) or U(lo, hi) values from a fixed seed.
Tensor<double> RandomNormal(const Shape& shape, uint64_t seed, double mean = 0, double stddev = 1);
Tensor<double> RandomUniform(const Shape& shape, uint64_t seed, double lo, double hi);

// Adds N(0, stddev^2) noise to each of `params` (seeds seed, seed + 1, ...): a model moved off its
// initial values, so that zero-initialised parts (the couplings' last convs) do something.
template <typename T>
void PerturbParameters(const std::vector<Var<T>>& params, uint64_t seed, double stddev) {
  for (Var<T> p : params) {
    const Tensor<double> noise = RandomNormal(p.value().shape(), seed++, 0, stddev);
    for (int64_t i = 0; i < p.numel(); ++i) p.mutable_value()[i] += static_cast<T>(noise[i]);
  }
}

namespace internal {

struct Mismatch {
  std::string check;
  int input;
  int64_t index;
  double analytic, numeric;
};
::testing::AssertionResult Report(const std::vector<Mismatch>& bad, int64_t n_checked,
                                  const std::string& what);
bool Close(double a, double b, double atol, double rtol);

template <typename S>
std::vector<Tensor<S>> ToJets(const std::vector<Tensor<double>>& x) {
  std::vector<Tensor<S>> out;
  for (const auto& t : x) {
    Tensor<S> j(t.shape());
    for (int64_t i = 0; i < t.numel(); ++i) j[i] = S(t[i]);
    out.push_back(j);
  }
  return out;
}

}  // namespace internal

template <typename F>
::testing::AssertionResult GradCheck(const F& f, const std::vector<Tensor<double>>& inputs,
                                     const GradCheckOptions& opts = {}) {
  using internal::Mismatch;
  const int n_in = static_cast<int>(inputs.size());
  auto checked = [&](int i) { return opts.differentiable.empty() || opts.differentiable[i]; };
  std::mt19937_64 rng(opts.seed);
  std::normal_distribution<double> normal;

  const Tensor<double> y0 = f(inputs);
  Tensor<double> g(y0.shape());
  for (int64_t j = 0; j < g.numel(); ++j) g[j] = normal(rng);
  double phi_scale = 0;
  for (int64_t j = 0; j < g.numel(); ++j) phi_scale += std::abs(g[j] * y0[j]);

  // J^T seed from the tape, one Var per input.
  auto reverse = [&](const Tensor<double>& seed, Tensor<double>* y_out) {
    std::vector<Var<double>> vars;
    for (int i = 0; i < n_in; ++i) vars.emplace_back(inputs[i].Clone(), checked(i));
    const Var<double> y = f(vars);
    if (y_out) *y_out = y.value();
    std::vector<Tensor<double>> grads(n_in);
    if (y.requires_grad()) Backward(y, seed);
    Tape<double>::Current().Clear();
    for (int i = 0; i < n_in; ++i)
      grads[i] = vars[i].has_grad() ? vars[i].grad() : Tensor<double>(inputs[i].shape());
    return grads;
  };
  Tensor<double> y_taped;
  const std::vector<Tensor<double>> analytic = reverse(g, &y_taped);
  if (y_taped.shape() != y0.shape())
    return ::testing::AssertionFailure() << "taped output shape " << y_taped.shape().ToString()
                                         << " differs from the kernel's " << y0.shape().ToString();
  for (int64_t j = 0; j < y0.numel(); ++j)
    if (!internal::Close(y_taped[j], y0[j], 1e-12, 1e-12))
      return ::testing::AssertionFailure() << "taped forward differs from the kernel at output "
                                           << j << ": " << y_taped[j] << " vs " << y0[j];

  // (a) adjoint test with single-direction jets.
  std::vector<Mismatch> bad;
  for (int k = 0; k < opts.adjoint_directions; ++k) {
    std::vector<Tensor<JetD1>> x = internal::ToJets<JetD1>(inputs);
    double rhs = 0, rhs_abs = 0;
    for (int i = 0; i < n_in; ++i) {
      if (!checked(i)) continue;
      for (int64_t e = 0; e < x[i].numel(); ++e) {
        const double u = normal(rng);
        x[i][e].v[0] = u;
        rhs += analytic[i][e] * u;
        rhs_abs += std::abs(analytic[i][e] * u);
      }
    }
    const Tensor<JetD1> y = f(x);
    double lhs = 0, lhs_abs = 0;
    for (int64_t j = 0; j < y.numel(); ++j) {
      lhs += g[j] * y[j].v[0];
      lhs_abs += std::abs(g[j] * y[j].v[0]);
    }
    const double scale = std::max({lhs_abs, rhs_abs, 1e-300});
    if (std::abs(lhs - rhs) > opts.adjoint_rtol * scale)
      bad.push_back({"adjoint <g,Ju> vs <J^T g,u>", -1, k, rhs, lhs});
  }
  if (!bad.empty()) return internal::Report(bad, opts.adjoint_directions, "adjoint test");

  // (b) full Jacobian for tiny problems: jet columns against reverse-mode rows.
  int64_t n_checked_entries = 0;
  for (int i = 0; i < n_in; ++i)
    if (checked(i)) n_checked_entries += inputs[i].numel();
  if (n_checked_entries <= opts.jacobian_max_inputs && y0.numel() <= opts.jacobian_max_outputs) {
    std::vector<std::pair<int, int64_t>> cols;
    for (int i = 0; i < n_in; ++i)
      if (checked(i))
        for (int64_t e = 0; e < inputs[i].numel(); ++e) cols.push_back({i, e});
    std::vector<std::vector<double>> jac_fwd(y0.numel(), std::vector<double>(cols.size()));
    for (size_t c0 = 0; c0 < cols.size(); c0 += kJetChunk) {
      std::vector<Tensor<JetD8>> x = internal::ToJets<JetD8>(inputs);
      for (size_t c = c0; c < std::min(cols.size(), c0 + kJetChunk); ++c)
        x[cols[c].first][cols[c].second].v[c - c0] = 1;
      const Tensor<JetD8> y = f(x);
      for (int64_t j = 0; j < y.numel(); ++j)
        for (size_t c = c0; c < std::min(cols.size(), c0 + kJetChunk); ++c)
          jac_fwd[j][c] = y[j].v[c - c0];
    }
    for (int64_t j = 0; j < y0.numel(); ++j) {
      Tensor<double> e_j(y0.shape());
      e_j[j] = 1;
      const std::vector<Tensor<double>> row = reverse(e_j, nullptr);
      double row_scale = 0;
      for (size_t c = 0; c < cols.size(); ++c) row_scale = std::max(row_scale, std::abs(jac_fwd[j][c]));
      for (size_t c = 0; c < cols.size(); ++c) {
        const double a = row[cols[c].first][cols[c].second], n = jac_fwd[j][c];
        if (!internal::Close(a, n, opts.jacobian_rtol * (1 + row_scale), opts.jacobian_rtol))
          bad.push_back({"jacobian d y[" + std::to_string(j) + "]", cols[c].first, cols[c].second,
                         a, n});
      }
    }
    if (!bad.empty())
      return internal::Report(bad, y0.numel() * static_cast<int64_t>(cols.size()),
                              "full-Jacobian test");
  }

  // (c) central differences of phi(x) = <g, f(x)>.
  auto phi = [&](const std::vector<Tensor<double>>& x) {
    const Tensor<double> y = f(x);
    double s = 0;
    for (int64_t j = 0; j < y.numel(); ++j) s += g[j] * y[j];
    return s;
  };
  const double atol = opts.fd_atol * (1 + phi_scale);
  int64_t n_fd = 0;
  for (int i = 0; i < n_in; ++i) {
    if (!checked(i)) continue;
    std::vector<int64_t> entries(inputs[i].numel());
    for (int64_t e = 0; e < inputs[i].numel(); ++e) entries[e] = e;
    if (static_cast<int64_t>(entries.size()) > opts.fd_max_entries) {
      std::shuffle(entries.begin(), entries.end(), rng);
      entries.resize(opts.fd_max_entries);
    }
    for (int64_t e : entries) {
      std::vector<Tensor<double>> x;
      for (const auto& t : inputs) x.push_back(t.Clone());
      const double x0 = inputs[i][e], h = opts.fd_rel_step * std::max(1.0, std::abs(x0));
      x[i][e] = x0 + h;
      const double up = phi(x);
      x[i][e] = x0 - h;
      const double down = phi(x);
      const double numeric = (up - down) / (2 * h);
      ++n_fd;
      if (!internal::Close(analytic[i][e], numeric, atol, opts.fd_rtol))
        bad.push_back({"central difference", i, e, analytic[i][e], numeric});
    }
  }
  if (!bad.empty()) return internal::Report(bad, n_fd, "central-difference test");
  return ::testing::AssertionSuccess();
}

// Float and double agree to float precision: forward values and J^T g of every input, with the
// same cotangent, relative to each tensor's largest magnitude. `f` is the GradCheck lambda.
template <typename F>
::testing::AssertionResult FloatMatchesDouble(const F& f, const std::vector<Tensor<double>>& inputs,
                                              double rtol = 1e-4,
                                              std::vector<bool> differentiable = {}) {
  auto checked = [&](size_t i) { return differentiable.empty() || differentiable[i]; };
  std::vector<Var<double>> vd;
  std::vector<Var<float>> vf;
  for (size_t i = 0; i < inputs.size(); ++i) {
    vd.emplace_back(inputs[i].Clone(), checked(i));
    vf.emplace_back(Cast<float>(inputs[i]), checked(i));
  }
  const Var<double> yd = f(vd);
  const Var<float> yf = f(vf);
  if (yd.shape() != yf.shape())
    return ::testing::AssertionFailure() << "float output shape " << yf.shape().ToString()
                                         << " vs double " << yd.shape().ToString();
  const Tensor<double> g = RandomNormal(yd.shape(), 11);
  if (yd.requires_grad()) {
    Backward(yd, g);
    Backward(yf, Cast<float>(g));
  }
  Tape<double>::Current().Clear();
  Tape<float>::Current().Clear();
  auto compare = [&](const Tensor<double>& d, const Tensor<float>& fl,
                     const std::string& what) -> ::testing::AssertionResult {
    double scale = 0;
    for (int64_t j = 0; j < d.numel(); ++j) scale = std::max(scale, std::abs(d[j]));
    for (int64_t j = 0; j < d.numel(); ++j)
      if (std::abs(d[j] - fl[j]) > rtol * (scale + 1e-6) || std::isnan(fl[j]))
        return ::testing::AssertionFailure() << what << "[" << j << "]: float " << fl[j]
                                             << " vs double " << d[j] << " (scale " << scale << ")";
    return ::testing::AssertionSuccess();
  };
  if (auto r = compare(yd.value(), yf.value(), "output"); !r) return r;
  for (size_t i = 0; i < inputs.size(); ++i) {
    if (!checked(i) || !vd[i].has_grad()) continue;
    if (!vf[i].has_grad()) return ::testing::AssertionFailure() << "float input " << i << " got no gradient";
    if (auto r = compare(vd[i].grad(), vf[i].grad(), "grad of input " + std::to_string(i)); !r)
      return r;
  }
  return ::testing::AssertionSuccess();
}

}  // namespace flowclas::testing

#endif  // FLOWCLAS_TESTS_GRADCHECK_H_
