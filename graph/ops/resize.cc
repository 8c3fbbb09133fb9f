#include "graph/ops/resize.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "graph/parallel.h"

namespace flowclas {

namespace {

// Throws unless x is [..., H, W] with rank 2 to 4, and the output size is positive.
Shape ResizedShape(const Shape& s, int64_t height, int64_t width, const char* op) {
  if (s.rank() < 2) ThrowShapeError(op, "needs a [..., H, W] tensor", s);
  if (height < 1 || width < 1 || s[-2] < 1 || s[-1] < 1)
    ThrowShapeError(
        op, "cannot resize to " + std::to_string(height) + " x " + std::to_string(width), s);
  Shape out = s;
  out[-2] = height;
  out[-1] = width;
  return out;
}

// Calls planes_fn(p0, p1) over the image planes [0, planes) on the thread pool; every plane (of
// plane_size outputs) is resized on its own.
template <typename F>
void ForEachPlane(int64_t planes, int64_t plane_size, const F& planes_fn) {
  ParallelFor(planes, planes_fn, MinChunkRows(plane_size));
}

template <typename S>
std::vector<S> AsScalars(const std::vector<double>& w) {
  std::vector<S> out(w.size());
  for (size_t i = 0; i < w.size(); ++i) out[i] = S(w[i]);
  return out;
}

// The adjoint of ResizeBilinear: the same two passes in reverse order, scattering instead of
// gathering.
template <typename T>
Tensor<T> ResizeBilinearBackward(const Tensor<T>& g, const Shape& in_shape) {
  const int64_t h_in = in_shape[-2], w_in = in_shape[-1], h_out = g.dim(-2), w_out = g.dim(-1);
  const LinearTaps th = BilinearTaps(h_in, h_out), tw = BilinearTaps(w_in, w_out);
  const std::vector<T> w0h = AsScalars<T>(th.w0), w1h = AsScalars<T>(th.w1);
  const std::vector<T> w0w = AsScalars<T>(tw.w0), w1w = AsScalars<T>(tw.w1);
  Tensor<T> g_x(in_shape);
  const int64_t planes = in_shape.numel() / (h_in * w_in);
  ForEachPlane(planes, h_out * w_out, [&](int64_t p0, int64_t p1) {
    std::vector<T> g_rows(h_in * w_out);
    for (int64_t p = p0; p < p1; ++p) {
      const T* gp = g.data() + p * h_out * w_out;
      T* gxp = g_x.data() + p * h_in * w_in;
      std::fill(g_rows.begin(), g_rows.end(), T(0));
      for (int64_t oh = 0; oh < h_out; ++oh) {
        const T* gr = gp + oh * w_out;
        T* t0 = g_rows.data() + th.i0[oh] * w_out;
        T* t1 = g_rows.data() + th.i1[oh] * w_out;
        const T a = w0h[oh], b = w1h[oh];
        // t0 and t1 are the same row when i0 == i1; adding in sequence is still right.
        for (int64_t ow = 0; ow < w_out; ++ow) {
          t0[ow] += a * gr[ow];
          t1[ow] += b * gr[ow];
        }
      }
      for (int64_t r = 0; r < h_in; ++r) {
        const T* t = g_rows.data() + r * w_out;
        T* gxr = gxp + r * w_in;
        for (int64_t ow = 0; ow < w_out; ++ow) {
          gxr[tw.i0[ow]] += w0w[ow] * t[ow];
          gxr[tw.i1[ow]] += w1w[ow] * t[ow];
        }
      }
    }
  });
  return g_x;
}

template <typename T>
Tensor<T> ResizeNearestBackward(const Tensor<T>& g, const Shape& in_shape, NearestMode mode) {
  const int64_t h_in = in_shape[-2], w_in = in_shape[-1], h_out = g.dim(-2), w_out = g.dim(-1);
  const std::vector<int64_t> ih = NearestIndices(h_in, h_out, mode),
                             iw = NearestIndices(w_in, w_out, mode);
  Tensor<T> g_x(in_shape);
  const int64_t planes = in_shape.numel() / (h_in * w_in);
  ForEachPlane(planes, h_out * w_out, [&](int64_t p0, int64_t p1) {
    for (int64_t p = p0; p < p1; ++p)
      for (int64_t oh = 0; oh < h_out; ++oh) {
        const T* gr = g.data() + (p * h_out + oh) * w_out;
        T* gxr = g_x.data() + (p * h_in + ih[oh]) * w_in;
        for (int64_t ow = 0; ow < w_out; ++ow) gxr[iw[ow]] += gr[ow];
      }
  });
  return g_x;
}

}  // namespace

LinearTaps BilinearTaps(int64_t in_size, int64_t out_size) {
  // With align_corners = false the scale is in / out even for a single output sample, which then
  // sits at the input's centre (as in torch 1.13, which made the fixture; older torch took x[0]).
  const double scale = static_cast<double>(in_size) / out_size;
  LinearTaps t;
  t.i0.resize(out_size);
  t.i1.resize(out_size);
  t.w0.resize(out_size);
  t.w1.resize(out_size);
  for (int64_t o = 0; o < out_size; ++o) {
    const double src = std::max(0.0, scale * (o + 0.5) - 0.5);
    const int64_t i0 = std::min(static_cast<int64_t>(src), in_size - 1);
    const double w1 = std::min(std::max(src - i0, 0.0), 1.0);
    t.i0[o] = i0;
    t.i1[o] = i0 < in_size - 1 ? i0 + 1 : i0;
    t.w0[o] = 1.0 - w1;
    t.w1[o] = w1;
  }
  return t;
}

std::vector<int64_t> NearestIndices(int64_t in_size, int64_t out_size, NearestMode mode) {
  // torch does this arithmetic in float (compute_scales_value<float>); doing it in double would
  // pick a different pixel where o * in / out lands within float rounding of an integer.
  const float scale = static_cast<float>(in_size) / static_cast<float>(out_size);
  std::vector<int64_t> src(out_size);
  for (int64_t o = 0; o < out_size; ++o) {
    int64_t i;
    if (mode == NearestMode::kNearest) {
      if (out_size == in_size)
        i = o;
      else if (out_size == 2 * in_size)
        i = o >> 1;
      else
        i = static_cast<int64_t>(std::floor(static_cast<float>(o) * scale));
    } else {
      // (o + 0.5) * scale is formed in double, then rounded to float before the floor.
      i = static_cast<int64_t>(
          std::floor(static_cast<float>((o + 0.5) * static_cast<double>(scale))));
    }
    src[o] = std::min(i, in_size - 1);
  }
  return src;
}

template <typename S>
Tensor<S> ResizeBilinear(const Tensor<S>& x, int64_t height, int64_t width) {
  auto y = Tensor<S>::Uninitialized(ResizedShape(x.shape(), height, width, "ResizeBilinear"));
  const int64_t h_in = x.dim(-2), w_in = x.dim(-1);
  const LinearTaps th = BilinearTaps(h_in, height), tw = BilinearTaps(w_in, width);
  const std::vector<S> w0h = AsScalars<S>(th.w0), w1h = AsScalars<S>(th.w1);
  const std::vector<S> w0w = AsScalars<S>(tw.w0), w1w = AsScalars<S>(tw.w1);
  // rows[r] = input row r interpolated to the output width, computed once per plane on first use
  // (row_plane[r] records for which plane it is current).
  const int64_t planes = x.numel() / (h_in * w_in);
  ForEachPlane(planes, height * width, [&](int64_t p0, int64_t p1) {
    std::vector<S> rows(h_in * width);
    std::vector<int64_t> row_plane(h_in, -1);
    for (int64_t p = p0; p < p1; ++p) {
      const S* xp = x.data() + p * h_in * w_in;
      S* yp = y.data() + p * height * width;
      auto row = [&](int64_t r) -> const S* {
        S* t = rows.data() + r * width;
        if (row_plane[r] != p) {
          const S* xr = xp + r * w_in;
          for (int64_t ow = 0; ow < width; ++ow)
            t[ow] = w0w[ow] * xr[tw.i0[ow]] + w1w[ow] * xr[tw.i1[ow]];
          row_plane[r] = p;
        }
        return t;
      };
      for (int64_t oh = 0; oh < height; ++oh) {
        const S* t0 = row(th.i0[oh]);
        const S* t1 = row(th.i1[oh]);
        const S a = w0h[oh], b = w1h[oh];
        S* yr = yp + oh * width;
        for (int64_t ow = 0; ow < width; ++ow) yr[ow] = a * t0[ow] + b * t1[ow];
      }
    }
  });
  return y;
}

template <typename S>
Tensor<S> ResizeNearest(const Tensor<S>& x, int64_t height, int64_t width, NearestMode mode) {
  auto y = Tensor<S>::Uninitialized(ResizedShape(x.shape(), height, width, "ResizeNearest"));
  const int64_t h_in = x.dim(-2), w_in = x.dim(-1);
  const std::vector<int64_t> ih = NearestIndices(h_in, height, mode),
                             iw = NearestIndices(w_in, width, mode);
  const int64_t planes = x.numel() / (h_in * w_in);
  ForEachPlane(planes, height * width, [&](int64_t p0, int64_t p1) {
    for (int64_t p = p0; p < p1; ++p)
      for (int64_t oh = 0; oh < height; ++oh) {
        const S* xr = x.data() + (p * h_in + ih[oh]) * w_in;
        S* yr = y.data() + (p * height + oh) * width;
        for (int64_t ow = 0; ow < width; ++ow) yr[ow] = xr[iw[ow]];
      }
  });
  return y;
}

template <typename T>
Var<T> ResizeBilinear(const Var<T>& x, int64_t height, int64_t width) {
  Var<T> y(ResizeBilinear(x.value(), height, width));
  if (NeedsGrad(x))
    Record(y, [x](const Tensor<T>& g) { x.AccumulateGrad(ResizeBilinearBackward(g, x.shape())); });
  return y;
}

template <typename T>
Var<T> ResizeNearest(const Var<T>& x, int64_t height, int64_t width, NearestMode mode) {
  Var<T> y(ResizeNearest(x.value(), height, width, mode));
  if (NeedsGrad(x)) {
    Record(y, [x, mode](const Tensor<T>& g) {
      x.AccumulateGrad(ResizeNearestBackward(g, x.shape(), mode));
    });
  }
  return y;
}

#define FLOWCLAS_INSTANTIATE_BILINEAR(S) \
  template Tensor<S> ResizeBilinear(const Tensor<S>&, int64_t, int64_t);
#define FLOWCLAS_INSTANTIATE_NEAREST(S) \
  template Tensor<S> ResizeNearest(const Tensor<S>&, int64_t, int64_t, NearestMode);
FLOWCLAS_FOR_EACH_SCALAR(FLOWCLAS_INSTANTIATE_BILINEAR)
FLOWCLAS_FOR_EACH_SCALAR(FLOWCLAS_INSTANTIATE_NEAREST)
FLOWCLAS_INSTANTIATE_NEAREST(uint8_t)
FLOWCLAS_INSTANTIATE_NEAREST(int32_t)
#define FLOWCLAS_INSTANTIATE_OPS(T)                                \
  template Var<T> ResizeBilinear(const Var<T>&, int64_t, int64_t); \
  template Var<T> ResizeNearest(const Var<T>&, int64_t, int64_t, NearestMode);
FLOWCLAS_FOR_EACH_REAL(FLOWCLAS_INSTANTIATE_OPS)

}  // namespace flowclas
