// Dumps an encoder's features per cell with the cell's majority label, for analyses outside the
// flow: docs/results.md's ceiling of the built-in encoder's features (bench/feature_ceiling.py
// fits Gaussian mixtures on inlier cells and a classifier on the test anomalies).
//
//   cell_features --data=synthetic:train --out=train.f32
//   cell_features --data=synthetic:test --out=test.f32 [--encoder=builtin]
//
// Output: float32 rows of [majority label, anomaly fraction (label 1 of an anomaly set; 0 for a
// semantic one), C features], one row per feature cell, frames in dataset order, cells row-major.
// The first line on stdout gives C, the grid and the number of frames. Frames must share one
// size (bench/feature_ceiling.py reads the grid from it).
//
// --images_out=DIR also writes each padded frame as DIR/<i>_img.png (RGB) and its labels as
// DIR/<i>_lab.png, for analyses that learn their own features (bench/scene_cnn_ceiling.py).
#include <gflags/gflags.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "data/dataset_spec.h"
#include "encoders/encoder_factory.h"

DEFINE_string(data, "synthetic:test", "dataset spec (data/dataset_spec.h)");
DEFINE_string(encoder, "builtin", "encoder spec (encoders/encoder_factory.h)");
DEFINE_string(out, "", "output file (float32 rows)");
DEFINE_string(images_out, "", "also write each padded frame and its labels as PNGs here");

int main(int argc, char** argv) {
  gflags::ParseCommandLineFlags(&argc, &argv, true);
  using namespace flowclas::data;
  namespace encoders = flowclas::encoders;
  try {
    if (FLAGS_out.empty()) throw std::invalid_argument("--out is required");
    if (!FLAGS_images_out.empty()) std::filesystem::create_directories(FLAGS_images_out);
    const std::unique_ptr<Dataset> data = OpenDataset(FLAGS_data);
    const std::unique_ptr<encoders::Encoder> encoder = encoders::OpenEncoder(FLAGS_encoder);
    std::ofstream out(FLAGS_out, std::ios::binary);
    if (!out) throw std::runtime_error(FLAGS_out + ": cannot write");
    const int s = encoder->stride();
    const bool anomaly = data->kind() == LabelKind::kAnomaly;  // else the fraction column is 0
    for (int64_t i = 0; i < data->size(); ++i) {
      const Sample sample = data->Get(i);
      const cv::Mat image = encoders::PadImage(
          sample.image,
          encoders::PaddingToMultiple(sample.image.size(), encoder->input_multiple()));
      const flowclas::Tensor<float> f = encoder->Encode({image});
      if (!FLAGS_images_out.empty()) {
        const std::string stem = FLAGS_images_out + "/" + std::to_string(i);
        cv::Mat bgr;
        cv::cvtColor(image, bgr, cv::COLOR_RGB2BGR);
        const encoders::Padding pad =
            encoders::PaddingToMultiple(sample.image.size(), encoder->input_multiple());
        if (!cv::imwrite(stem + "_img.png", bgr) ||
            !cv::imwrite(stem + "_lab.png", encoders::PadLabels(sample.labels, pad)))
          throw std::runtime_error(stem + "_*.png: cannot write");
      }
      const int64_t c = f.dim(1), h = f.dim(2), w = f.dim(3);
      if (i == 0)
        std::cout << "C " << c << " grid " << h << " x " << w << " frames " << data->size() << "\n";
      for (int64_t y = 0; y < h; ++y)
        for (int64_t x = 0; x < w; ++x) {
          std::array<int, 256> count{};
          int pixels = 0;
          for (int yy = y * s; yy < std::min<int>((y + 1) * s, sample.labels.rows); ++yy)
            for (int xx = x * s; xx < std::min<int>((x + 1) * s, sample.labels.cols);
                 ++xx, ++pixels)
              ++count[sample.labels.at<uint8_t>(yy, xx)];
          int majority = 0;
          for (int l = 1; l < 256; ++l)
            if (count[l] > count[majority]) majority = l;
          if (pixels == 0) majority = 255;  // a cell of padding only is void
          const float anomaly_fraction =
              anomaly && pixels ? static_cast<float>(count[1]) / static_cast<float>(pixels) : 0.0f;
          const float head[2] = {static_cast<float>(majority), anomaly_fraction};
          out.write(reinterpret_cast<const char*>(head), sizeof(head));
          for (int64_t k = 0; k < c; ++k) {
            const float v = f.at(0, k, y, x);
            out.write(reinterpret_cast<const char*>(&v), sizeof(v));
          }
        }
    }
    if (!out.flush()) throw std::runtime_error(FLAGS_out + ": write failed");
  } catch (const std::exception& e) {
    std::cerr << "cell_features: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
