// The exported ONNX graph under OpenCV DNN against the native scorer, on one synthetic anomaly
// scene of --height x --width: the time per image of each (median of --repeats, after one
// warm-up), the largest score difference, and the export's size. With --input=features (a graph
// exported with --chain_encoder=false, or any non-ONNX encoder) both start from the same
// features, so the times compare the scoring path after the encoder; with --input=image (the
// encoder chained in front) they compare encoder + scoring.
//
//   onnx_vs_native --checkpoint=runs/latest --onnx=model.onnx [--scene_out=scene.png]
//
// --scene_out also writes the scene (BGR PNG), the input .ci/install_check.sh scores with the
// installed example.

#include <gflags/gflags.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <opencv2/dnn.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "data/synthetic_scene.h"
#include "deploy/scoring.h"
#include "encoders/onnx_encoder.h"

DEFINE_string(checkpoint, "", "run folder or checkpoint.bin (required)");
DEFINE_string(onnx, "", "the graph flowclas_export wrote for --height x --width (required)");
DEFINE_int32(height, 256, "scene height");
DEFINE_int32(width, 512, "scene width");
DEFINE_int32(repeats, 5, "timed runs of each");
DEFINE_string(input, "features", "the graph's input: features | image (encoder chained in front)");
DEFINE_string(scene_out, "", "also write the scene here (PNG)");

namespace {

template <typename F>
double MedianMs(F f) {
  f();
  std::vector<double> ms;
  for (int i = 0; i < FLAGS_repeats; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::nth_element(ms.begin(), ms.begin() + ms.size() / 2, ms.end());
  return ms[ms.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  gflags::ParseCommandLineFlags(&argc, &argv, true);
  using namespace flowclas;
  const deploy::TrainedScorer trained(FLAGS_checkpoint, "", ScoreFormula::kOfficial);
  const encoders::Encoder& encoder = trained.encoder();
  data::SyntheticSceneOptions o;
  o.height = FLAGS_height;
  o.width = FLAGS_width;
  const cv::Mat rgb = data::GenerateAnomalyScene(7, o).image;
  if (!FLAGS_scene_out.empty()) {
    cv::Mat bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    cv::imwrite(FLAGS_scene_out, bgr);
  }
  const cv::Mat padded =
      encoders::PadImage(rgb, encoders::PaddingToMultiple(rgb.size(), encoder.input_multiple()));
  const Tensor<float> f = encoder.Encode({padded});
  const int dims[] = {1, static_cast<int>(f.dim(1)), static_cast<int>(f.dim(2)),
                      static_cast<int>(f.dim(3))};
  const cv::Mat blob(4, dims, CV_32F, const_cast<float*>(f.data()));

  const bool image_input = FLAGS_input == "image";
  const auto* onnx_encoder = dynamic_cast<const encoders::OnnxEncoder*>(&encoder);
  if (image_input && !onnx_encoder) {
    std::fprintf(stderr, "--input=image needs an ONNX encoder (%s is not)\n",
                 encoder.name().c_str());
    return 2;
  }
  Tensor<float> native;
  const double native_ms = MedianMs([&] {
    native = trained.model().AnomalyScore(image_input ? encoder.Encode({padded}) : f, padded.rows,
                                          padded.cols);
  });
  cv::dnn::Net net = cv::dnn::readNetFromONNX(FLAGS_onnx);
  const cv::Mat pixels = image_input
                             ? cv::dnn::blobFromImage(padded, 1.0, cv::Size(), cv::Scalar(),
                                                      onnx_encoder->description().bgr, false)
                             : cv::Mat();
  cv::Mat dnn;
  const double dnn_ms = MedianMs([&] {
    if (image_input)
      net.setInput(pixels, "image");
    else
      net.setInput(blob, "features");
    dnn = net.forward("score");
  });
  double diff = 0;
  for (int64_t i = 0; i < native.numel(); ++i)
    diff = std::max(diff, static_cast<double>(std::abs(native.data()[i] - dnn.ptr<float>()[i])));
  std::printf(
      "%s: %sfeatures 1 x %d x %d x %d -> score %d x %d; export %ju bytes; "
      "native %.2f ms, OpenCV DNN %.2f ms (%.2fx); max |score diff| %.3g\n",
      FLAGS_onnx.c_str(), image_input ? "image -> " : "", dims[1], dims[2], dims[3], padded.rows,
      padded.cols, static_cast<uintmax_t>(std::filesystem::file_size(FLAGS_onnx)), native_ms,
      dnn_ms, dnn_ms / native_ms, diff);
  return diff < 1e-4 ? 0 : 1;
}
