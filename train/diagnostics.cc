#include "train/diagnostics.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <vector>

#include "graph/tape.h"

namespace flowclas::train {

namespace {

// "L_Lovasz" -> "lovasz": the log line's name of the term.
std::string TermKey(const char* name) {
  std::string key(name);
  if (key.rfind("L_", 0) == 0) key.erase(0, 2);
  std::transform(key.begin(), key.end(), key.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return key;
}

// The gradients of `params`, one after another, as one vector (zeros where there is none).
std::vector<float> FlatGradient(const std::vector<Var<float>>& params) {
  std::vector<float> flat;
  for (const Var<float>& p : params) {
    if (p.has_grad())
      flat.insert(flat.end(), p.grad().data(), p.grad().data() + p.numel());
    else
      flat.resize(flat.size() + p.numel(), 0.0f);
  }
  return flat;
}

double Dot(const std::vector<float>& a, const std::vector<float>& b, size_t begin, size_t end) {
  double sum = 0;
  for (size_t i = begin; i < end; ++i) sum += static_cast<double>(a[i]) * b[i];
  return sum;
}

}  // namespace

ContrastiveSizes ContrastiveSizesOf(int64_t n, bool background) {
  const int64_t ones = 2 * n, zeros = background ? 2 * n : n;  // labels 1 and 0 in the contrast set
  return {.n = n,
          .anchors = 2 * n,
          .contrast = ones + zeros,
          .positives = n * (ones - 1) + n * (zeros - 1),
          .negatives = n * zeros + n * ones};
}

StepDiagnostics DiagnoseTerms(const HybridResult<float>& result, const FlowClasModel<float>& model,
                              const dist::ProcessGroup* group) {
  const auto start = std::chrono::steady_clock::now();
  StepDiagnostics d;
  // The parameters as [flow side; heads], and where the heads begin in their flat gradient.
  const std::vector<Var<float>> heads = model.HeadParameters();
  std::vector<Var<float>> params;
  size_t split = 0, total = 0;
  for (const Var<float>& p : model.Parameters()) {
    const bool is_head = std::any_of(heads.begin(), heads.end(),
                                     [&](const Var<float>& h) { return h.node() == p.node(); });
    if (!is_head) params.push_back(p), split += p.numel();
  }
  params.insert(params.end(), heads.begin(), heads.end());
  for (const Var<float>& p : params) total += p.numel();

  std::vector<std::string> keys;
  std::vector<std::vector<float>> grads;
  for (const WeightedTerm<float>& t : result.weighted) {
    if (t.weight == 0) continue;
    keys.push_back(TermKey(t.name));
    if (t.name == std::string("L_con")) d.contrastive = true;
    // A term without a gradient (L_con at N = 0) still joins the ranks' sum, as zeros.
    if (t.value.requires_grad())
      Backward(t.value, Tensor<float>(t.value.shape(), static_cast<float>(t.weight)),
               {.retain_tape = true});
    grads.push_back(FlatGradient(params));
    for (const Var<float>& p : params) p.ZeroGrad();
    if (group) {
      std::vector<float>& g = grads.back();
      group->AllreduceSum(g.data(), static_cast<int64_t>(g.size()));
      for (float& x : g) x /= static_cast<float>(group->size());
    }
  }

  // Gram matrices <g_t, g_u> of the two sides; the whole model's is their sum.
  const size_t terms = keys.size();
  auto gram = [&](size_t begin, size_t end) {
    std::vector<std::vector<double>> m(terms, std::vector<double>(terms));
    for (size_t t = 0; t < terms; ++t)
      for (size_t u = t; u < terms; ++u) m[t][u] = m[u][t] = Dot(grads[t], grads[u], begin, end);
    return m;
  };
  const std::vector<std::vector<double>> flow = gram(0, split), head = gram(split, total);
  std::vector<std::vector<double>> all = flow;
  for (size_t t = 0; t < terms; ++t)
    for (size_t u = 0; u < terms; ++u) all[t][u] += head[t][u];
  using Gram = const std::vector<std::vector<double>>*;
  for (const auto& [name, m] :
       {std::pair<const char*, Gram>{"flow", &flow}, std::pair<const char*, Gram>{"heads", &head},
        std::pair<const char*, Gram>{"all", &all}}) {
    for (size_t t = 0; t < terms; ++t) {
      const double norm_t = std::sqrt((*m)[t][t]);
      if (norm_t == 0) continue;
      d.norm[name][keys[t]] = norm_t;
      for (size_t u = t + 1; u < terms; ++u)
        if ((*m)[u][u] > 0)
          d.cosine[name][keys[t] + "/" + keys[u]] =
              std::clamp((*m)[t][u] / (norm_t * std::sqrt((*m)[u][u])), -1.0, 1.0);
    }
  }
  if (d.contrastive) {
    d.sets = ContrastiveSizesOf(result.contrastive_n, result.contrastive_background);
    if (group) {  // the sums over the ranks' own sets; exact as doubles
      double sizes[5] = {double(d.sets.n), double(d.sets.anchors), double(d.sets.contrast),
                         double(d.sets.positives), double(d.sets.negatives)};
      group->AllreduceSum(sizes, 5);
      d.sets = {.n = int64_t(sizes[0]),
                .anchors = int64_t(sizes[1]),
                .contrast = int64_t(sizes[2]),
                .positives = int64_t(sizes[3]),
                .negatives = int64_t(sizes[4])};
    }
  }
  d.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return d;
}

nlohmann::json ToJson(const StepDiagnostics& d) {
  nlohmann::json j = {{"grad_norm", d.norm}, {"cosine", d.cosine}, {"seconds", d.seconds}};
  if (d.contrastive)
    j["contrastive"] = {{"n", d.sets.n},
                        {"anchors", d.sets.anchors},
                        {"contrast", d.sets.contrast},
                        {"positives", d.sets.positives},
                        {"negatives", d.sets.negatives}};
  return j;
}

}  // namespace flowclas::train
