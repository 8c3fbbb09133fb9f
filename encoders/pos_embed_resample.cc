#include "encoders/pos_embed_resample.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace flowclas::encoders {

template <typename S>
std::vector<S> BicubicWeights(int in_size, int out_size, double offset, bool antialias) {
  std::vector<S> wt(static_cast<size_t>(out_size) * in_size, S(0));
  if (!antialias) {
    // PyTorch's upsample_bicubic2d: the scale is 1 / scale_factor in the op's precision.
    const S scale = static_cast<S>(1.0 / ((out_size + offset) / in_size));
    const S a = S(-0.75);
    auto conv1 = [&](S x) { return ((a + S(2)) * x - (a + S(3))) * x * x + S(1); };
    auto conv2 = [&](S x) { return ((a * x - S(5) * a) * x + S(8) * a) * x - S(4) * a; };
    for (int i = 0; i < out_size; ++i) {
      const S u = scale * (S(i) + S(0.5)) - S(0.5);
      const S fl = std::floor(u);
      const S t = u - fl;
      const S c[4] = {conv2(t + S(1)), conv1(t), conv1(S(1) - t), conv2(S(2) - t)};
      for (int k = 0; k < 4; ++k) {
        const int j = std::clamp(static_cast<int>(fl) - 1 + k, 0, in_size - 1);
        wt[static_cast<size_t>(i) * in_size + j] += c[k];
      }
    }
    return wt;
  }
  // PyTorch's _upsample_bicubic2d_aa (PIL's filter with a = -0.5).
  const S scale = static_cast<S>(in_size) / static_cast<S>(out_size);
  const S support = scale >= S(1) ? S(2) * scale : S(2);
  const S invscale = scale >= S(1) ? S(1) / scale : S(1);
  auto filter = [](S x) {
    const S a = S(-0.5);
    if (x < S(0)) x = -x;
    if (x < S(1)) return ((a + S(2)) * x - (a + S(3))) * x * x + S(1);
    if (x < S(2)) return (((x - S(5)) * x + S(8)) * x - S(4)) * a;
    return S(0);
  };
  for (int i = 0; i < out_size; ++i) {
    const S center = scale * (S(i) + S(0.5));
    const int64_t xmin = std::max<int64_t>(static_cast<int64_t>(center - support + S(0.5)), 0);
    const int64_t xmax =
        std::min<int64_t>(static_cast<int64_t>(center + support + S(0.5)), in_size);
    S total = 0;
    for (int64_t j = xmin; j < xmax; ++j) {
      const S v = filter((S(j) - center + S(0.5)) * invscale);
      wt[static_cast<size_t>(i) * in_size + j] = v;
      total += v;
    }
    if (total != S(0))
      for (int64_t j = xmin; j < xmax; ++j) wt[static_cast<size_t>(i) * in_size + j] /= total;
  }
  return wt;
}

template <typename S>
Tensor<S> ResamplePosEmbed(const Tensor<S>& grid, int m, int h, int w, double offset,
                           bool antialias) {
  const int64_t d = grid.numel() / (static_cast<int64_t>(m) * m);
  if (grid.numel() != static_cast<int64_t>(m) * m * d || h <= 0 || w <= 0)
    throw std::invalid_argument("ResamplePosEmbed: grid of " + std::to_string(grid.numel()) +
                                " values is not " + std::to_string(m) + " x " + std::to_string(m) +
                                " tokens");
  const std::vector<S> wy = BicubicWeights<S>(m, h, offset, antialias);
  const std::vector<S> wx = BicubicWeights<S>(m, w, offset, antialias);
  // Along x first (as PyTorch's separable antialiased kernel does), then along y.
  std::vector<S> tmp(static_cast<size_t>(m) * w * d, S(0));
  for (int a = 0; a < m; ++a)
    for (int j = 0; j < w; ++j) {
      S* out = tmp.data() + (static_cast<size_t>(a) * w + j) * d;
      for (int b = 0; b < m; ++b) {
        const S c = wx[static_cast<size_t>(j) * m + b];
        if (c == S(0)) continue;
        const S* in = grid.data() + (static_cast<size_t>(a) * m + b) * d;
        for (int64_t k = 0; k < d; ++k) out[k] += c * in[k];
      }
    }
  Tensor<S> out(Shape{static_cast<int64_t>(h) * w, d});
  for (int i = 0; i < h; ++i)
    for (int a = 0; a < m; ++a) {
      const S c = wy[static_cast<size_t>(i) * m + a];
      if (c == S(0)) continue;
      for (int j = 0; j < w; ++j) {
        S* o = out.data() + (static_cast<size_t>(i) * w + j) * d;
        const S* in = tmp.data() + (static_cast<size_t>(a) * w + j) * d;
        for (int64_t k = 0; k < d; ++k) o[k] += c * in[k];
      }
    }
  return out;
}

template std::vector<float> BicubicWeights<float>(int, int, double, bool);
template std::vector<double> BicubicWeights<double>(int, int, double, bool);
template Tensor<float> ResamplePosEmbed(const Tensor<float>&, int, int, int, double, bool);
template Tensor<double> ResamplePosEmbed(const Tensor<double>&, int, int, int, double, bool);

}  // namespace flowclas::encoders
