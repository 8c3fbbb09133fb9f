#include "data/synthetic_scene.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "data/cityscapes.h"
#include "data/label_lut.h"
#include "data/rng.h"
#include "data/synthetic_shapes.h"

namespace flowclas::data {
namespace {

// Paints `color` (or `texture` where given) and `label` over `mask`.
void Paint(Sample* s, const cv::Mat& mask, const cv::Scalar& color, int label) {
  s->image.setTo(color, mask);
  s->labels.setTo(label, mask);
}
void PaintTexture(Sample* s, const cv::Mat& mask, const cv::Mat& texture, int label) {
  texture.copyTo(s->image, mask);
  s->labels.setTo(label, mask);
}
cv::Mat PolyMask(cv::Size size, const std::vector<cv::Point>& pts) {
  cv::Mat m = cv::Mat::zeros(size, CV_8UC1);
  cv::fillPoly(m, std::vector<std::vector<cv::Point>>{pts}, cv::Scalar(255), cv::LINE_8);
  return m;
}
cv::Mat RectMask(cv::Size size, cv::Rect r) {
  cv::Mat m = cv::Mat::zeros(size, CV_8UC1);
  r &= cv::Rect(0, 0, size.width, size.height);
  if (!r.empty()) m(r).setTo(255);
  return m;
}
cv::Scalar Jitter(const cv::Scalar& c, double amount, std::mt19937_64& rng) {
  cv::Scalar o;
  for (int k = 0; k < 3; ++k) o[k] = std::clamp(c[k] + UniformReal(rng, -amount, amount), 0.0, 255.0);
  return o;
}

// Geometry shared by the painter and the anomaly placement.
struct RoadGeometry {
  int horizon = 0;
  cv::Point vanish;
  double left_bottom = 0, right_bottom = 0;  // road edges at the bottom row (x)
  double walk = 0;                           // sidewalk width at the bottom row
  // Road edge x at row y.
  double Left(int y, int H) const {
    const double t = double(y - horizon) / std::max(1, H - horizon);
    return vanish.x + (left_bottom - vanish.x) * t;
  }
  double Right(int y, int H) const {
    const double t = double(y - horizon) / std::max(1, H - horizon);
    return vanish.x + (right_bottom - vanish.x) * t;
  }
};

// Every painter below draws from `rng` in the order PaintRoadScene calls them, each in a fixed
// order of its own: a scene is a pure function of its seed, and the default training run's data
// depends on that order.

// The horizon, the vanishing point and the road's and sidewalks' width at the bottom row.
RoadGeometry DrawRoadGeometry(std::mt19937_64& rng, int H, int W) {
  RoadGeometry g;
  g.horizon = static_cast<int>(H * UniformReal(rng, 0.36, 0.5));
  g.vanish = cv::Point(static_cast<int>(W * UniformReal(rng, 0.35, 0.65)), g.horizon);
  g.left_bottom = W * UniformReal(rng, -0.25, 0.12);
  g.right_bottom = W * UniformReal(rng, 0.88, 1.25);
  g.walk = W * UniformReal(rng, 0.12, 0.3);
  return g;
}

// Sky: a vertical gradient between two colours of one of three moods, down to the horizon; below
// it terrain, which sidewalk and road cover later.
void PaintSkyAndGround(Sample* s, const RoadGeometry& g, std::mt19937_64& rng) {
  const cv::Size size = s->image.size();
  const int mood = static_cast<int>(UniformInt(rng, 0, 2));
  cv::Scalar top, bottom;
  if (mood == 0) {
    top = Jitter({70, 120, 200}, 25, rng), bottom = Jitter({170, 200, 235}, 20, rng);
  } else if (mood == 1) {
    top = Jitter({90, 80, 140}, 25, rng), bottom = Jitter({240, 160, 100}, 25, rng);
  } else {
    top = Jitter({150, 155, 160}, 20, rng), bottom = Jitter({200, 200, 205}, 15, rng);
  }
  for (int r = 0; r <= g.horizon; ++r) {
    const double t = double(r) / std::max(1, g.horizon);
    const cv::Scalar c = top * (1 - t) + bottom * t;
    s->image.row(r).setTo(c);
    s->labels.row(r).setTo(kSky);
  }
  Paint(s, RectMask(size, {0, g.horizon, size.width, size.height - g.horizon}),
        Jitter({110, 120, 70}, 25, rng), kTerrain);
}

// A building filling `box`, with a grid of darker (or lit) windows that are still building.
void PaintBuilding(Sample* s, const cv::Rect& box, std::mt19937_64& rng) {
  const cv::Scalar wall = Jitter({150, 135, 120}, 60, rng);
  Paint(s, RectMask(s->image.size(), box), wall, kBuilding);
  const int ww = std::max(2, box.width / 8), wh = std::max(2, box.height / 12);
  const cv::Scalar win =
      Bernoulli(rng, 0.3) ? Jitter({230, 210, 140}, 20, rng) : Jitter({60, 70, 85}, 20, rng);
  for (int wy = box.y + wh; wy + wh < box.y + box.height; wy += 2 * wh)
    for (int wx = box.x + ww; wx + ww < box.x + box.width; wx += 2 * ww)
      cv::rectangle(s->image, cv::Rect(wx, wy, ww, wh) & box, win, cv::FILLED, cv::LINE_8);
}

// A tree bw wide and bh tall standing on row `base` from column x: trunk (vegetation, as
// Cityscapes labels trees) and a noisy crown.
void PaintTree(Sample* s, int x, int bw, int bh, int base, std::mt19937_64& rng) {
  const cv::Size size = s->image.size();
  const cv::Point c(x + bw / 2, base - bh / 2);
  cv::Mat crown = cv::Mat::zeros(size, CV_8UC1);
  cv::ellipse(crown, c, cv::Size(bw / 2 + 1, bh / 2 + 1), 0, 0, 360, cv::Scalar(255), cv::FILLED,
              cv::LINE_8);
  crown |= RectMask(size, {c.x - std::max(1, bw / 12), c.y, std::max(2, bw / 6), base - c.y});
  cv::Mat leaves(size, CV_8UC3, Jitter({60, 120, 50}, 30, rng));
  AddNoise(&leaves, 18, rng);
  PaintTexture(s, crown, leaves, kVegetation);
}

// Skyline: buildings and trees standing on the horizon, left to right, near ones (at the sides)
// taller.
void PaintSkyline(Sample* s, const RoadGeometry& g, std::mt19937_64& rng) {
  const int H = s->image.rows, W = s->image.cols;
  int x = static_cast<int>(-UniformInt(rng, 0, W / 10));
  while (x < W) {
    const int bw = static_cast<int>(W * UniformReal(rng, 0.06, 0.18));
    const double side = std::abs((x + bw / 2.0) - g.vanish.x) / W;  // 0 centre .. ~0.6 edges
    const int bh = static_cast<int>(H * (UniformReal(rng, 0.08, 0.2) + side * 0.5));
    const int base = g.horizon + static_cast<int>(H * 0.02 + side * H * 0.25);
    const cv::Rect box(x, std::max(0, base - bh), bw, std::min(H, base) - std::max(0, base - bh));
    if (Bernoulli(rng, 0.7))
      PaintBuilding(s, box, rng);
    else
      PaintTree(s, x, bw, bh, base, rng);
    x += bw + static_cast<int>(UniformInt(rng, 0, W / 30));
  }
}

// Sidewalks and road in perspective, with a dashed centre marking (road label, white paint).
void PaintRoad(Sample* s, const RoadGeometry& g, std::mt19937_64& rng) {
  const cv::Size size = s->image.size();
  const int H = size.height, ymax = H - 1;
  const cv::Point bl(static_cast<int>(g.left_bottom), ymax),
      br(static_cast<int>(g.right_bottom), ymax);
  const cv::Point wl(static_cast<int>(g.left_bottom - g.walk), ymax),
      wr(static_cast<int>(g.right_bottom + g.walk), ymax);
  cv::Mat walk_tex(size, CV_8UC3, Jitter({170, 160, 150}, 30, rng));
  AddNoise(&walk_tex, 8, rng);
  PaintTexture(s, PolyMask(size, {g.vanish, wl, bl}), walk_tex, kSidewalk);
  PaintTexture(s, PolyMask(size, {g.vanish, br, wr}), walk_tex, kSidewalk);
  cv::Mat road_tex(size, CV_8UC3, Jitter({85, 85, 90}, 20, rng));
  AddNoise(&road_tex, 10, rng);
  const cv::Mat road = PolyMask(size, {g.vanish, bl, br});
  PaintTexture(s, road, road_tex, kRoad);
  const int dashes = 6;
  for (int d = 0; d < dashes; ++d) {
    const double t0 = std::pow(double(2 * d) / (2 * dashes), 2.0),
                 t1 = std::pow(double(2 * d + 1) / (2 * dashes), 2.0);
    const int y0 = g.horizon + static_cast<int>(t0 * (H - g.horizon)),
              y1 = g.horizon + static_cast<int>(t1 * (H - g.horizon));
    const double mid0 = (g.Left(y0, H) + g.Right(y0, H)) / 2,
                 mid1 = (g.Left(y1, H) + g.Right(y1, H)) / 2;
    const double w0 = 0.01 * (g.Right(y0, H) - g.Left(y0, H)),
                 w1 = 0.01 * (g.Right(y1, H) - g.Left(y1, H));
    std::vector<cv::Point> dash = {{cvRound(mid0 - w0), y0},
                                   {cvRound(mid0 + w0), y0},
                                   {cvRound(mid1 + w1), y1},
                                   {cvRound(mid1 - w1), y1}};
    cv::Mat m = PolyMask(size, dash) & road;
    s->image.setTo(Jitter({235, 235, 225}, 10, rng), m);
  }
}

// Up to three poles on the sidewalks, most with a sign.
void PaintPoles(Sample* s, const RoadGeometry& g, std::mt19937_64& rng) {
  const cv::Size size = s->image.size();
  const int H = size.height, W = size.width;
  const int poles = static_cast<int>(UniformInt(rng, 0, 3));
  for (int p = 0; p < poles; ++p) {
    const int y = g.horizon + static_cast<int>((H - g.horizon) * UniformReal(rng, 0.15, 0.7));
    const bool left = Bernoulli(rng, 0.5);
    const double t = double(y - g.horizon) / (H - g.horizon);
    const int px =
        static_cast<int>(left ? g.Left(y, H) - 0.5 * g.walk * t : g.Right(y, H) + 0.5 * g.walk * t);
    const int ph = static_cast<int>(H * 0.55 * t + 6),
              pw = std::max(1, static_cast<int>(W * 0.006 * t + 1));
    Paint(s, RectMask(size, {px - pw / 2, y - ph, pw, ph}), Jitter({90, 90, 95}, 20, rng), kPole);
    if (Bernoulli(rng, 0.6)) {
      const int sw = std::max(3, 6 * pw);
      Paint(s, RectMask(size, {px - sw / 2, y - ph, sw, sw}),
            Bernoulli(rng, 0.5) ? cv::Scalar(30, 80, 200) : cv::Scalar(220, 40, 40), kTrafficSign);
    }
  }
}

// Up to max_vehicles cars and trucks on the road, sized by their distance and painted far ones
// first, so that near ones occlude them.
void PaintVehicles(Sample* s, const RoadGeometry& g, int max_vehicles, std::mt19937_64& rng) {
  const cv::Size size = s->image.size();
  const int H = size.height;
  const int n = static_cast<int>(UniformInt(rng, 0, max_vehicles));
  std::vector<double> depth(n);
  for (double& t : depth) t = UniformReal(rng, 0.08, 0.75);
  std::sort(depth.begin(), depth.end());
  for (double t : depth) {
    const int y = g.horizon + static_cast<int>(t * (H - g.horizon));
    const double lx = g.Left(y, H), rx = g.Right(y, H);
    const double roadw = rx - lx;
    const bool truck = Bernoulli(rng, 0.2);
    const int vw = static_cast<int>(roadw * UniformReal(rng, 0.22, 0.32));
    const int vh =
        static_cast<int>(vw * (truck ? UniformReal(rng, 0.9, 1.2) : UniformReal(rng, 0.55, 0.75)));
    const int vx = static_cast<int>(UniformReal(rng, lx, std::max(lx + 1, rx - vw)));
    const cv::Rect body(vx, y - vh, vw, vh);
    const cv::Scalar paint = RandomColor(rng, 20, 230);
    Paint(s, RectMask(size, body), paint, truck ? kTruck : kCar);
    const cv::Rect glass(vx + vw / 8, y - vh + vh / 8, vw * 3 / 4, vh / 3);
    s->image.setTo(Jitter({50, 60, 75}, 15, rng), RectMask(size, glass));
    const int wheel = std::max(1, vh / 5);
    cv::Mat wheels = cv::Mat::zeros(size, CV_8UC1);
    cv::circle(wheels, {vx + vw / 5, y}, wheel, cv::Scalar(255), cv::FILLED, cv::LINE_8);
    cv::circle(wheels, {vx + vw * 4 / 5, y}, wheel, cv::Scalar(255), cv::FILLED, cv::LINE_8);
    Paint(s, wheels, {25, 25, 25}, truck ? kTruck : kCar);
  }
}

// Light (brightness and a colour cast), then sensor noise.
void ApplyLight(Sample* s, double noise_sigma, std::mt19937_64& rng) {
  const double gain = UniformReal(rng, 0.65, 1.2);
  // One draw per statement, last channel first: C++ leaves the order of a call's arguments open,
  // and this is the order GCC gives cv::Scalar(draw, draw, draw), which a scene must keep whatever
  // the compiler.
  const double cast_2 = UniformReal(rng, 0.9, 1.1);
  const double cast_1 = UniformReal(rng, 0.9, 1.1);
  const double cast_0 = UniformReal(rng, 0.9, 1.1);
  const cv::Scalar cast(cast_0, cast_1, cast_2);
  std::vector<cv::Mat> ch;
  cv::split(s->image, ch);
  for (int k = 0; k < 3; ++k) ch[k].convertTo(ch[k], CV_8U, gain * cast[k]);
  cv::merge(ch, s->image);
  AddNoise(&s->image, noise_sigma, rng);
}

// The ego vehicle's hood: a dark ellipse rising from the bottom edge, void.
void PaintHood(Sample* s, std::mt19937_64& rng) {
  const int H = s->image.rows, W = s->image.cols;
  const int hood = static_cast<int>(H * UniformReal(rng, 0.04, 0.08));
  cv::Mat m = cv::Mat::zeros(s->image.size(), CV_8UC1);
  cv::ellipse(m, {W / 2, H + hood}, {W * 3 / 4, 2 * hood}, 0, 0, 360, cv::Scalar(255), cv::FILLED,
              cv::LINE_8);
  Paint(s, m, Jitter({40, 40, 45}, 10, rng), kVoidLabel);
}

// A road scene in layers, back to front; `geo` receives its geometry (for the anomaly placement).
Sample PaintRoadScene(std::mt19937_64& rng, const SyntheticSceneOptions& o, RoadGeometry* geo) {
  const cv::Size size(o.width, o.height);
  Sample s;
  s.image = cv::Mat(size, CV_8UC3, cv::Scalar::all(0));
  s.labels = cv::Mat(size, CV_8UC1, cv::Scalar(kVoidLabel));
  *geo = DrawRoadGeometry(rng, o.height, o.width);
  PaintSkyAndGround(&s, *geo, rng);
  PaintSkyline(&s, *geo, rng);
  PaintRoad(&s, *geo, rng);
  PaintPoles(&s, *geo, rng);
  PaintVehicles(&s, *geo, o.max_vehicles, rng);
  ApplyLight(&s, o.noise_sigma, rng);
  if (o.ego_hood) PaintHood(&s, rng);
  return s;
}

}  // namespace

Sample GenerateRoadScene(uint64_t seed, const SyntheticSceneOptions& options) {
  std::mt19937_64 rng(SplitMix64(seed));
  RoadGeometry geo;
  Sample s = PaintRoadScene(rng, options, &geo);
  s.name = "synthetic_scene_" + std::to_string(seed);
  return s;
}

Sample GenerateAnomalyScene(uint64_t seed, const SyntheticSceneOptions& options) {
  std::mt19937_64 rng(SplitMix64(seed ^ 0xA5A5A5A5ull));
  RoadGeometry geo;
  Sample s = PaintRoadScene(rng, options, &geo);
  const int H = options.height, W = options.width;
  // Every non-void pixel is an inlier before the anomalies arrive.
  cv::Mat labels(s.labels.size(), CV_8UC1, cv::Scalar(kInlierLabel));
  labels.setTo(kVoidLabel, s.labels == kVoidLabel);
  const cv::Mat hood = s.labels == kVoidLabel;
  const int n = static_cast<int>(UniformInt(rng, 1, 3));
  for (int i = 0; i < n; ++i) {
    const double t = UniformReal(rng, 0.25, 0.85);
    const int y = geo.horizon + static_cast<int>(t * (H - geo.horizon));
    const double lx = geo.Left(y, H), rx = geo.Right(y, H);
    const double radius = std::max(4.0, (rx - lx) * UniformReal(rng, 0.04, 0.1));
    const int x = static_cast<int>(UniformReal(rng, std::max(0.0, lx), std::min<double>(W, rx)));
    cv::Mat m = DrawShape(ShapeFamily::kTestAnomaly, s.image.size(),
                          {x, y - static_cast<int>(radius)}, radius, rng);
    m.setTo(0, hood);  // the hood stays in front of everything
    cv::Mat tex = MakeTexture(ShapeFamily::kTestAnomaly, s.image.size(), rng);
    AddNoise(&tex, options.noise_sigma, rng);
    tex.copyTo(s.image, m);
    labels.setTo(kAnomalyLabel, m);
  }
  s.labels = labels;
  s.name = "synthetic_anomaly_" + std::to_string(seed);
  return s;
}

OutlierSample GenerateOutlierObject(uint64_t seed, int height, int width) {
  std::mt19937_64 rng(SplitMix64(seed ^ 0x5A5A5A5Aull));
  const cv::Size size(width, height);
  OutlierSample o;
  // A photo-like background: smooth colour field plus noise.
  o.image = cv::Mat(size, CV_8UC3);
  const cv::Scalar a = RandomColor(rng), b = RandomColor(rng);
  const cv::Mat f = SmoothNoise(size, 4, rng);
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c) {
      const float v = f.at<float>(r, c);
      cv::Vec3b& px = o.image.at<cv::Vec3b>(r, c);
      for (int k = 0; k < 3; ++k) px[k] = cv::saturate_cast<uint8_t>(a[k] * (1 - v) + b[k] * v);
    }
  const double radius = std::min(width, height) * UniformReal(rng, 0.2, 0.4);
  // y first, as in ApplyLight: GCC's order for the arguments of cv::Point(draw, draw).
  const double cy = UniformReal(rng, 0.35, 0.65);
  const double cx = UniformReal(rng, 0.35, 0.65);
  const cv::Point c(static_cast<int>(width * cx), static_cast<int>(height * cy));
  const cv::Mat m = DrawShape(ShapeFamily::kTrainOutlier, size, c, radius, rng);
  MakeTexture(ShapeFamily::kTrainOutlier, size, rng).copyTo(o.image, m);
  AddNoise(&o.image, 5, rng);
  o.mask = cv::Mat::zeros(size, CV_8UC1);
  o.mask.setTo(kOutlierLabel, m);
  o.name = "synthetic_outlier_" + std::to_string(seed);
  return o;
}

}  // namespace flowclas::data
