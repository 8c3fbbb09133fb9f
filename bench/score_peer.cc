// score_peer: times the native scoring of one image's features, the path flowclas_infer and the
// Detector take after the encoder (FlowClasModel::Evaluate: the input norm, the flow, the
// Gaussian base, the score upsampled to the image and log p_Z per cell), for
// bench/compare_ort.py, which runs it in turns with bench/ort_peer.js on the graph
// flowclas_export wrote from the same checkpoint.
//
//   score_peer --checkpoint=/tmp/cpu.bin --feature_height=32 --feature_width=64
//              --height=256 --width=512 --input_out=/tmp/f.f32 --outputs_out=/tmp/ours
//   score_peer ... --encoder=espnetv2_s2.0_cityscapes     # with an ONNX encoder in the process
//
//   input    features ~ N(0, 1), 1 x C x feature_height x feature_width, from --seed
//            (std::mt19937_64, std::normal_distribution); --input_out writes them (raw float32,
//            C order), the file ort_peer.js reads, so both sides score the same numbers
//   encoder  --encoder (a spec, encoders/encoder_factory.h) opens an encoder and encodes one
//            image of height x width (cv::randu pixels) before the timing, as a user's process
//            holds one; its features are not scored (their C may not be the model's). With an
//            OpenCV DNN encoder this is the process the GEMM backend once had to change for
//            (graph/ops/gemm.h; the JSON's "gemm" says which backend ran)
//   timing   --warmup untimed evaluations, then --iters timed: the median and the minimum in ms;
//            peak RSS = ru_maxrss / 1024 at the end
//   outputs  --outputs_out=PREFIX writes PREFIX.score.f32 (1 x 1 x height x width) and
//            PREFIX.log_likelihood.f32 (1 x 1 x h x w), raw float32, as ort_peer.js names its
//            outputs; the JSON line holds each output's sum (in double, in memory order)

#include <gflags/gflags.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <exception>
#include <fstream>
#include <memory>
#include <opencv2/core.hpp>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "encoders/encoder_factory.h"
#include "graph/ops/gemm.h"
#include "graph/parallel.h"
#include "graph/process_setup.h"
#include "model_io/checkpoint.h"

DEFINE_string(checkpoint, "", "checkpoint.bin or run folder (required)");
DEFINE_int32(feature_height, 32, "h, feature rows");
DEFINE_int32(feature_width, 64, "w, feature columns");
DEFINE_int32(height, 256, "H, the score's rows (the padded image)");
DEFINE_int32(width, 512, "W, the score's columns");
DEFINE_string(encoder, "", "an encoder spec to hold in the process (see above); empty: none");
DEFINE_int32(threads, 2, "worker threads");
DEFINE_int32(warmup, 1, "untimed evaluations first");
DEFINE_int32(iters, 5, "timed evaluations");
DEFINE_uint64(seed, 0, "seed of the features");
DEFINE_string(input_out, "", "write the features here (raw float32)");
DEFINE_string(outputs_out, "", "write PREFIX.score.f32 and PREFIX.log_likelihood.f32");

namespace {

using flowclas::Shape;
using flowclas::Tensor;

double Ms(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

void WriteRaw(const std::string& path, const Tensor<float>& t) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(t.data()),
            static_cast<std::streamsize>(sizeof(float) * t.numel()));
  if (!out) throw std::runtime_error(path + ": could not write");
}

double Sum(const Tensor<float>& t) {
  double s = 0;
  for (int64_t i = 0; i < t.numel(); ++i) s += t[i];
  return s;
}

int Run() {
  if (FLAGS_checkpoint.empty() || FLAGS_feature_height < 1 || FLAGS_feature_width < 1 ||
      FLAGS_height < 1 || FLAGS_width < 1 || FLAGS_iters < 1 || FLAGS_warmup < 0) {
    std::fprintf(stderr, "score_peer: --checkpoint is required; sizes and --iters positive\n");
    return 2;
  }
  flowclas::SetNumThreads(FLAGS_threads);
  const flowclas::model_io::LoadedModel loaded = flowclas::model_io::LoadModel(FLAGS_checkpoint);
  const flowclas::FlowClasModel<float>& model = *loaded.model;
  const int64_t c = model.options().flow.channels;

  std::unique_ptr<flowclas::encoders::Encoder> encoder;
  double encode_ms = 0;
  if (!FLAGS_encoder.empty()) {
    encoder = flowclas::encoders::OpenEncoder(FLAGS_encoder);
    cv::Mat image(FLAGS_height, FLAGS_width, CV_8UC3);
    cv::RNG(FLAGS_seed).fill(image, cv::RNG::UNIFORM, 0, 256);
    const auto t0 = std::chrono::steady_clock::now();
    encoder->Encode({image});
    encode_ms = Ms(t0);
  }

  std::mt19937_64 rng(FLAGS_seed);
  std::normal_distribution<float> normal(0.f, 1.f);
  Tensor<float> features(Shape{1, c, FLAGS_feature_height, FLAGS_feature_width});
  for (int64_t i = 0; i < features.numel(); ++i) features[i] = normal(rng);
  if (!FLAGS_input_out.empty()) WriteRaw(FLAGS_input_out, features);

  std::vector<double> ms;
  flowclas::Evaluation<float> e;
  for (int it = 0; it < FLAGS_warmup + FLAGS_iters; ++it) {
    const auto t0 = std::chrono::steady_clock::now();
    e = model.Evaluate(features, FLAGS_height, FLAGS_width);
    if (it >= FLAGS_warmup) ms.push_back(Ms(t0));
  }
  if (!FLAGS_outputs_out.empty()) {
    WriteRaw(FLAGS_outputs_out + ".score.f32", e.score);
    WriteRaw(FLAGS_outputs_out + ".log_likelihood.f32", e.log_likelihood);
  }
  std::sort(ms.begin(), ms.end());
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  std::printf(
      "{\"side\": \"ours\", \"checkpoint\": \"%s\", \"C\": %lld, \"params\": %lld, "
      "\"flow\": \"%s\", \"features\": [1, %lld, %d, %d], \"score\": [1, 1, %d, %d], "
      "\"encoder\": \"%s\", \"encode_ms\": %.3f, \"gemm\": \"%s\", \"threads\": %d, "
      "\"ms\": %.3f, \"min_ms\": %.3f, \"peak_rss_mib\": %.1f, "
      "\"sums\": {\"score\": %.9g, \"log_likelihood\": %.9g}}\n",
      FLAGS_checkpoint.c_str(), static_cast<long long>(c),
      static_cast<long long>(model.NumParameters()), model.flow().spec_text().c_str(),
      static_cast<long long>(c), FLAGS_feature_height, FLAGS_feature_width, FLAGS_height,
      FLAGS_width, encoder ? encoder->name().c_str() : "none", encode_ms,
      flowclas::GemmBackendName(flowclas::ActiveGemmBackend()), flowclas::NumThreads(),
      ms[ms.size() / 2], ms[0], usage.ru_maxrss / 1024.0, Sum(e.score), Sum(e.log_likelihood));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // As flowclas_infer starts (graph/process_setup.h): freed tensors stay mapped between
  // evaluations.
  flowclas::KeepFreedMemory();
  gflags::SetUsageMessage("times the native scoring of one image's features");
  gflags::ParseCommandLineFlags(&argc, &argv, true);
  try {
    return Run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "score_peer: error: %s\n", e.what());
    return 1;
  }
}
