#include "data/synthetic_shapes.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <opencv2/imgproc.hpp>

#include "data/rng.h"

namespace flowclas::data {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::vector<cv::Point> RadialOutline(cv::Point c, int n, std::mt19937_64& rng,
                                     const std::function<double(double)>& radius) {
  std::vector<cv::Point> pts;
  const double phase = UniformReal(rng, 0, 2 * kPi);
  for (int i = 0; i < n; ++i) {
    const double a = phase + 2 * kPi * i / n;
    const double r = radius(a - phase);
    pts.emplace_back(static_cast<int>(std::lround(c.x + r * std::cos(a))),
                     static_cast<int>(std::lround(c.y + r * std::sin(a))));
  }
  return pts;
}

void Fill(cv::Mat* m, const std::vector<cv::Point>& pts, int v = 255) {
  cv::fillPoly(*m, std::vector<std::vector<cv::Point>>{pts}, cv::Scalar(v), cv::LINE_8);
}

}  // namespace

// One draw per statement, last channel first: the order GCC gave the three draws as arguments of
// one call (which C++ leaves open), so the scenes are the same with every compiler.
cv::Scalar RandomColor(std::mt19937_64& rng, int lo, int hi) {
  const double c2 = static_cast<double>(UniformInt(rng, lo, hi));
  const double c1 = static_cast<double>(UniformInt(rng, lo, hi));
  const double c0 = static_cast<double>(UniformInt(rng, lo, hi));
  return cv::Scalar(c0, c1, c2);
}

void AddNoise(cv::Mat* image, double sigma, std::mt19937_64& rng) {
  cv::Mat noise(image->size(), CV_16SC3);
  cv::RNG cvrng(rng());
  cvrng.fill(noise, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(sigma));
  cv::Mat acc;
  image->convertTo(acc, CV_16SC3);
  acc += noise;
  acc.convertTo(*image, CV_8UC3);
}

cv::Mat SmoothNoise(cv::Size size, int cells, std::mt19937_64& rng) {
  const int gw = std::max(2, cells), gh = std::max(2, cells * size.height / std::max(1, size.width));
  cv::Mat grid(gh, gw, CV_32F);
  for (int r = 0; r < gh; ++r)
    for (int c = 0; c < gw; ++c) grid.at<float>(r, c) = static_cast<float>(Uniform01(rng));
  cv::Mat out;
  cv::resize(grid, out, size, 0, 0, cv::INTER_CUBIC);
  cv::min(cv::max(out, 0.f), 1.f, out);
  return out;
}

cv::Mat DrawShape(ShapeFamily family, cv::Size size, cv::Point c, double radius,
                  std::mt19937_64& rng) {
  cv::Mat m = cv::Mat::zeros(size, CV_8UC1);
  const int kind = static_cast<int>(UniformInt(rng, 0, 3));
  const double R = std::max(3.0, radius);
  if (family == ShapeFamily::kTrainOutlier) {
    switch (kind) {
      case 0: {  // ellipse
        const cv::Size axes(static_cast<int>(R), static_cast<int>(R * UniformReal(rng, 0.4, 1.0)));
        cv::ellipse(m, c, axes, UniformReal(rng, 0, 180), 0, 360, cv::Scalar(255), cv::FILLED,
                    cv::LINE_8);
        break;
      }
      case 1: {  // rotated rectangle
        cv::RotatedRect rr(c, cv::Size2f(static_cast<float>(2 * R),
                                         static_cast<float>(2 * R * UniformReal(rng, 0.3, 1.0))),
                           static_cast<float>(UniformReal(rng, 0, 180)));
        cv::Point2f p[4];
        rr.points(p);
        std::vector<cv::Point> pts;
        for (auto& q : p) pts.emplace_back(cvRound(q.x), cvRound(q.y));
        Fill(&m, pts);
        break;
      }
      case 2: {  // convex polygon: random points on a circle, in angular order
        const int n = static_cast<int>(UniformInt(rng, 5, 8));
        std::vector<double> angles(n);
        for (double& a : angles) a = UniformReal(rng, 0, 2 * kPi);
        std::sort(angles.begin(), angles.end());
        std::vector<cv::Point> pts;
        for (double a : angles)
          pts.emplace_back(cvRound(c.x + R * std::cos(a)), cvRound(c.y + R * std::sin(a)));
        std::vector<cv::Point> hull;
        cv::convexHull(pts, hull);
        Fill(&m, hull);
        break;
      }
      default: {  // triangle
        auto pts = RadialOutline(c, 3, rng, [&](double) { return R * UniformReal(rng, 0.7, 1.0); });
        Fill(&m, pts);
        break;
      }
    }
  } else {
    switch (kind) {
      case 0: {  // star
        const int spikes = static_cast<int>(UniformInt(rng, 5, 8));
        const double inner = UniformReal(rng, 0.35, 0.55);
        auto pts = RadialOutline(c, 2 * spikes, rng, [&](double a) {
          const int k = static_cast<int>(std::lround(a / (kPi / spikes)));
          return (k % 2 == 0) ? R : R * inner;
        });
        Fill(&m, pts);
        break;
      }
      case 1: {  // wobbly blob: radius with several harmonics
        const double a2 = UniformReal(rng, 0.1, 0.25), a3 = UniformReal(rng, 0.1, 0.3),
                     a5 = UniformReal(rng, 0.05, 0.2), p2 = UniformReal(rng, 0, 6.28),
                     p3 = UniformReal(rng, 0, 6.28), p5 = UniformReal(rng, 0, 6.28);
        auto pts = RadialOutline(c, 72, rng, [&](double a) {
          return R * (0.75 + a2 * std::sin(2 * a + p2) + a3 * std::sin(3 * a + p3) +
                      a5 * std::sin(5 * a + p5));
        });
        Fill(&m, pts);
        break;
      }
      case 2: {  // crescent: a disc minus an offset disc
        cv::circle(m, c, static_cast<int>(R), cv::Scalar(255), cv::FILLED, cv::LINE_8);
        const double a = UniformReal(rng, 0, 2 * kPi);
        const cv::Point off(cvRound(c.x + 0.55 * R * std::cos(a)), cvRound(c.y + 0.55 * R * std::sin(a)));
        cv::circle(m, off, static_cast<int>(0.85 * R), cv::Scalar(0), cv::FILLED, cv::LINE_8);
        break;
      }
      default: {  // cross / plus
        const double t = R * UniformReal(rng, 0.25, 0.4);
        const double ang = UniformReal(rng, 0, kPi / 2);
        for (int arm = 0; arm < 2; ++arm) {
          cv::RotatedRect rr(c, cv::Size2f(static_cast<float>(2 * R), static_cast<float>(2 * t)),
                             static_cast<float>((ang + arm * kPi / 2) * 180 / kPi));
          cv::Point2f p[4];
          rr.points(p);
          std::vector<cv::Point> pts;
          for (auto& q : p) pts.emplace_back(cvRound(q.x), cvRound(q.y));
          Fill(&m, pts);
        }
        break;
      }
    }
  }
  return m;
}

cv::Mat MakeTexture(ShapeFamily family, cv::Size size, std::mt19937_64& rng) {
  cv::Mat t(size, CV_8UC3);
  const cv::Scalar a = RandomColor(rng), b = RandomColor(rng);
  const int kind = static_cast<int>(UniformInt(rng, 0, 3));
  const double period = UniformReal(rng, 4, 16);
  const double ang = UniformReal(rng, 0, kPi);
  const double ca = std::cos(ang), sa = std::sin(ang);
  if (family == ShapeFamily::kTrainOutlier) {
    if (kind == 3) {  // Gaussian noise around a colour
      t.setTo(a);
      AddNoise(&t, UniformReal(rng, 20, 50), rng);
      return t;
    }
    for (int r = 0; r < size.height; ++r)
      for (int c = 0; c < size.width; ++c) {
        double w = 0;
        if (kind == 0) {  // stripes
          w = std::fmod(std::abs(c * ca + r * sa), period) < period / 2 ? 1 : 0;
        } else if (kind == 1) {  // checkerboard
          w = ((static_cast<int>(c / period) + static_cast<int>(r / period)) % 2) ? 1 : 0;
        } else {  // linear gradient
          w = 0.5 + 0.5 * std::sin((c * ca + r * sa) / (4 * period));
        }
        cv::Vec3b& px = t.at<cv::Vec3b>(r, c);
        for (int k = 0; k < 3; ++k) px[k] = cv::saturate_cast<uint8_t>(a[k] * (1 - w) + b[k] * w);
      }
    return t;
  }
  // Test anomaly textures.
  if (kind == 1) {  // camouflage: three colours by thresholds of a smooth field
    const cv::Scalar d = RandomColor(rng);
    const cv::Mat f = SmoothNoise(size, static_cast<int>(UniformInt(rng, 6, 14)), rng);
    for (int r = 0; r < size.height; ++r)
      for (int c = 0; c < size.width; ++c) {
        const float v = f.at<float>(r, c);
        const cv::Scalar& s = v < 0.4f ? a : (v < 0.6f ? b : d);
        t.at<cv::Vec3b>(r, c) = cv::Vec3b(cv::saturate_cast<uint8_t>(s[0]),
                                          cv::saturate_cast<uint8_t>(s[1]),
                                          cv::saturate_cast<uint8_t>(s[2]));
      }
    return t;
  }
  const double cx = UniformReal(rng, 0, size.width), cy = UniformReal(rng, 0, size.height);
  for (int r = 0; r < size.height; ++r)
    for (int c = 0; c < size.width; ++c) {
      double w = 0;
      if (kind == 0) {  // polka dots on a hexagonal-ish grid
        const double gx = std::fmod(c + (static_cast<int>(r / period) % 2) * period / 2, period) -
                          period / 2;
        const double gy = std::fmod(r, period) - period / 2;
        w = gx * gx + gy * gy < (period * period) / 9 ? 1 : 0;
      } else if (kind == 2) {  // concentric rings
        w = std::fmod(std::hypot(c - cx, r - cy), period) < period / 2 ? 1 : 0;
      } else {  // cross-hatching
        const bool h1 = std::fmod(std::abs(c * ca + r * sa), period) < 1.5;
        const bool h2 = std::fmod(std::abs(-c * sa + r * ca), period) < 1.5;
        w = (h1 || h2) ? 1 : 0;
      }
      cv::Vec3b& px = t.at<cv::Vec3b>(r, c);
      for (int k = 0; k < 3; ++k) px[k] = cv::saturate_cast<uint8_t>(a[k] * (1 - w) + b[k] * w);
    }
  return t;
}

}  // namespace flowclas::data
