// The ONNX export (export/onnx_export.h) run as users run it: the written file loaded by OpenCV
// DNN (cv::dnn::readNetFromONNX), fed the encoder's features and matched with the C++ model's
// anomaly score and log-likelihood to 1e-4, on synthetic scenes with the tiny trained run, and on
// a real frame through a real ONNX encoder, both with the features as input and with the
// encoder's graph chained in front, when ../shared/data has them (else skipped, saying so).
#include "export/onnx_export.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/dnn.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "data/synthetic_scene.h"
#include "deploy/scoring.h"
#include "encoders/builtin_encoder.h"
#include "encoders/encoder_factory.h"
#include "encoders/onnx_encoder.h"
#include "tests/gradcheck.h"
#include "tests/temp_path.h"
#include "tests/test_data.h"
#include "tests/tiny_run.h"

namespace flowclas::export_onnx {
namespace {

cv::Mat AsBlob(const Tensor<float>& t) {
  const int dims[] = {static_cast<int>(t.dim(0)), static_cast<int>(t.dim(1)),
                      static_cast<int>(t.dim(2)), static_cast<int>(t.dim(3))};
  return cv::Mat(4, dims, CV_32F, const_cast<float*>(t.data())).clone();
}

double MaxAbsDiff(const cv::Mat& blob, const Tensor<float>& t) {
  EXPECT_EQ(static_cast<int64_t>(blob.total()), t.numel());
  double m = 0;
  for (int64_t i = 0; i < t.numel(); ++i)
    m = std::max(m, static_cast<double>(std::abs(blob.ptr<float>()[i] - t.data()[i])));
  return m;
}

// Exports `model` for images of `padded` size, scores `images` through OpenCV DNN and the C++
// model, returns the largest score / log-likelihood differences.
std::pair<double, double> MatchThroughOpenCvDnn(const FlowClasModel<float>& model,
                                                const encoders::Encoder& encoder,
                                                const std::vector<cv::Mat>& images,
                                                ScoreFormula formula, const std::string& name) {
  const cv::Size padded = encoders::PaddedSize(images[0].size(), encoder.input_multiple());
  const cv::Size grid = encoder.FeatureSize(images[0].size());
  const std::string path = ::flowclas::testing::UniqueTempPath(name + ".onnx");
  WriteOnnx(ScoringModel(model, {.feature_height = grid.height,
                                 .feature_width = grid.width,
                                 .image_height = padded.height,
                                 .image_width = padded.width,
                                 .formula = formula}),
            path);
  cv::dnn::Net net = cv::dnn::readNetFromONNX(path);
  double score_diff = 0, ll_diff = 0;
  for (const cv::Mat& image : images) {
    const Tensor<float> f = encoder.Encode({encoders::PadImage(
        image, encoders::PaddingToMultiple(image.size(), encoder.input_multiple()))});
    net.setInput(AsBlob(f), "features");
    std::vector<cv::Mat> out;
    net.forward(out, std::vector<std::string>{"score", "log_likelihood"});
    score_diff =
        std::max(score_diff,
                 MaxAbsDiff(out[0], model.AnomalyScore(f, padded.height, padded.width, formula)));
    ll_diff = std::max(ll_diff, MaxAbsDiff(out[1], model.LogLikelihood(f)));
  }
  std::cout << name << ": " << std::filesystem::file_size(path) << " bytes, max |score diff| "
            << score_diff << ", max |log-likelihood diff| " << ll_diff << "\n";
  return {score_diff, ll_diff};
}

std::vector<cv::Mat> SyntheticImages() {
  data::SyntheticSceneOptions o;
  o.height = 64;
  o.width = 128;
  std::vector<cv::Mat> images;
  for (uint64_t seed = 0; seed < 3; ++seed)
    images.push_back(data::GenerateAnomalyScene(seed, o).image);
  return images;
}

TEST(OnnxExport, OpenCvDnnMatchesTheModelOnSyntheticScenes) {
  const deploy::TrainedScorer trained(testing::TinyTrainedRun(), "", ScoreFormula::kOfficial);
  for (ScoreFormula formula :
       {ScoreFormula::kOfficial, ScoreFormula::kPaper, ScoreFormula::kDensity}) {
    const auto [score, ll] =
        MatchThroughOpenCvDnn(trained.model(), trained.encoder(), SyntheticImages(), formula,
                              std::string("tiny_") + NameOf(formula));
    EXPECT_LT(score, 1e-4);
    // log p_Z sums C per-dimension log-densities: each to 1e-4.
    EXPECT_LT(ll, 1e-4 * static_cast<double>(trained.model().options().flow.channels));
  }
}

// Every flow whose layers all have an ONNX mapping (export/flow_layer_export.h): one line each.
const char* const kExportedFlows[] = {
    "2x[actnorm, permute, affine_coupling(subnet=residual, clamp=2, clamp_kind=tanh)]",
    "2x[actnorm, permute, affine_coupling(subnet=simple, clamp=1.5, clamp_kind=tanh_scaled)]",
    "fastflow(steps=2)",
    "2x[actnorm, invconv, affine_coupling(subnet=residual, clamp=2, clamp_kind=tanh)]",
};

class ExportedFlow : public ::testing::TestWithParam<const char*> {};

TEST_P(ExportedFlow, OpenCvDnnMatchesAModelWithoutInputNorm) {
  // A built-in-encoder model with no LayerNorm, its parameters moved off their initial values
  // so that every layer's log-det varies (the density formula sums them).
  const encoders::BuiltinEncoder encoder;
  FlowClasModel<float> model(
      {.flow = {.channels = encoders::BuiltinEncoder::kChannels, .spec = GetParam()},
       .projection_channels = 0,
       .num_classes = 0,
       .input_norm = InputNorm::kNone});
  const std::vector<cv::Mat> images = SyntheticImages();
  const Tensor<float> first = encoder.Encode({images[0]});
  model.InitializeFromData(first);
  testing::PerturbParameters(model.Parameters(), 40, 0.05);
  // Far from trained, log p_Z reaches thousands of nats: its float error is relative.
  double ll_scale = 0;
  for (const cv::Mat& image : images) {
    const Tensor<float> ll = model.LogLikelihood(encoder.Encode({image}));
    for (int64_t i = 0; i < ll.numel(); ++i) ll_scale = std::max(ll_scale, std::abs(1.0 * ll[i]));
  }
  for (ScoreFormula formula : {ScoreFormula::kOfficial, ScoreFormula::kDensity}) {
    const auto [score, ll] = MatchThroughOpenCvDnn(model, encoder, images, formula,
                                                   std::string("flow_") + NameOf(formula));
    EXPECT_LT(score, 1e-4);
    EXPECT_LT(ll, 1e-5 * std::max(ll_scale, 1.0)) << "largest |log p_Z| " << ll_scale;
  }
}

INSTANTIATE_TEST_SUITE_P(Flows, ExportedFlow, ::testing::ValuesIn(kExportedFlows));

bool HaveOnnxChecker() {
  return std::system("/usr/bin/python3 -c 'import onnx' 2> /dev/null") == 0;
}

// scripts/check_onnx.py on `path`: the ONNX checker, as .ci/install_check.sh runs it.
int RunOnnxChecker(const std::string& path) {
  return std::system(
      ("/usr/bin/python3 " FLOWCLAS_SOURCE_DIR "/scripts/check_onnx.py " + path).c_str());
}

TEST(OnnxExport, TheOnnxCheckerAcceptsTheExport) {
  if (!HaveOnnxChecker())
    GTEST_SKIP() << "no /usr/bin/python3 with onnx (Debian's python3-onnx): checker not run";
  const deploy::TrainedScorer trained(testing::TinyTrainedRun(), "", ScoreFormula::kOfficial);
  const std::string path = ::flowclas::testing::UniqueTempPath("checked.onnx");
  WriteOnnx(ScoringModel(
                trained.model(),
                {.feature_height = 8, .feature_width = 16, .image_height = 64, .image_width = 128}),
            path);
  EXPECT_EQ(RunOnnxChecker(path), 0);
}

TEST(OnnxExport, SimpleSubnetAndScaledClampMapToo) {
  FlowClasModelOptions o;
  o.flow.channels = 16;
  o.flow.blocks = 2;
  o.flow.subnet = SubnetKind::kSimple;
  o.flow.coupling.clamp_kind = SoftClampKind::kTanhScaled;
  o.projection_channels = 0;
  o.num_classes = 0;
  FlowClasModel<float> model(o);
  // Non-zero last convs: perturb every parameter so the couplings do something.
  testing::PerturbParameters(model.Parameters(), 1, 0.05);
  std::mt19937 rng(1);
  std::normal_distribution<float> noise(0.0f, 0.05f);
  Tensor<float> f(Shape{1, 16, 6, 10});
  for (int64_t i = 0; i < f.numel(); ++i) f.data()[i] = noise(rng) * 20 + 0.1f * (i % 7);
  model.InitializeFromData(f);
  const std::string path = ::flowclas::testing::UniqueTempPath("simple.onnx");
  WriteOnnx(
      ScoringModel(
          model, {.feature_height = 6, .feature_width = 10, .image_height = 48, .image_width = 80}),
      path);
  cv::dnn::Net net = cv::dnn::readNetFromONNX(path);
  net.setInput(AsBlob(f), "features");
  std::vector<cv::Mat> out;
  net.forward(out, std::vector<std::string>{"score", "log_likelihood"});
  EXPECT_LT(MaxAbsDiff(out[0], model.AnomalyScore(f, 48, 80)), 1e-4);
  EXPECT_LT(MaxAbsDiff(out[1], model.LogLikelihood(f)), 1e-3);
}

// An untrained 2-block flow on `encoder`'s features of `frame` (its Actnorms initialised from
// them, as training does), exported with the features as input and with the encoder chained in
// front; both matched through OpenCV DNN and (when it is installed) the ONNX checker.
void CheckWithRealEncoder(const encoders::OnnxEncoder& encoder, const cv::Mat& frame) {
  const Tensor<float> f = encoder.Encode({frame});
  FlowClasModelOptions o;
  o.flow.channels = encoder.channels();
  o.flow.blocks = 2;
  o.projection_channels = 0;
  o.num_classes = 0;
  FlowClasModel<float> model(o);
  model.InitializeFromData(f);
  const auto [score, ll] = MatchThroughOpenCvDnn(model, encoder, {frame}, ScoreFormula::kOfficial,
                                                 "real_features_" + encoder.name());
  EXPECT_LT(score, 1e-4);

  // The encoder's own graph in front: raw pixel values in, the same scores out.
  EncoderGraph e{
      .tap = encoder.tap_name(), .scale = encoder.input_scale(), .offset = encoder.input_offset()};
  std::ifstream in(encoder.model_path(), std::ios::binary);
  ASSERT_TRUE(e.model.ParseFromIstream(&in)) << encoder.model_path();
  const std::string path = ::flowclas::testing::UniqueTempPath("real_chained.onnx");
  WriteOnnx(ChainEncoder(e,
                         ScoringModel(model, {.feature_height = f.dim(2),
                                              .feature_width = f.dim(3),
                                              .image_height = frame.rows,
                                              .image_width = frame.cols}),
                         frame.rows, frame.cols),
            path);
  cv::dnn::Net net = cv::dnn::readNetFromONNX(path);
  net.setInput(cv::dnn::blobFromImage(frame, 1.0, cv::Size(), cv::Scalar(),
                                      /*swapRB=*/encoder.description().bgr, /*crop=*/false),
               "image");
  const cv::Mat chained = net.forward("score");
  const double diff = MaxAbsDiff(chained, model.AnomalyScore(f, frame.rows, frame.cols));
  std::cout << "real_chained_" << encoder.name() << ": " << std::filesystem::file_size(path)
            << " bytes, max |score diff| " << diff << "\n";
  EXPECT_LT(diff, 1e-4);
  if (HaveOnnxChecker()) {
    EXPECT_EQ(RunOnnxChecker(path), 0);
  }
}

// ESPNetv2 (opset 11) and MobileNet (opset 10, raised to 11 when chained).
TEST(OnnxExport, OpenCvDnnMatchesOnARealFrameWithRealEncoders) {
  REQUIRE_SHARED_DATA(frame_dir, "fishyscapes_static");
  cv::Mat frame;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(frame_dir))
    if (entry.path().extension() == ".png" || entry.path().extension() == ".jpg") {
      frame = cv::imread(entry.path().string(), cv::IMREAD_COLOR);
      if (!frame.empty()) break;
    }
  if (frame.empty()) GTEST_SKIP() << frame_dir << " holds no colour image: skipped";
  cv::cvtColor(frame, frame, cv::COLOR_BGR2RGB);
  cv::resize(frame, frame, cv::Size(512, 256), 0, 0, cv::INTER_AREA);
  for (const char* name : {"espnetv2_s2.0_cityscapes", "mobilenet_v1_0.75_imagenet"}) {
    std::unique_ptr<encoders::Encoder> opened;
    try {
      opened = encoders::OpenEncoder(name);
    } catch (const std::exception& e) {
      std::cout << "no encoder " << name << " (" << e.what() << "): not checked\n";
      continue;
    }
    SCOPED_TRACE(name);
    CheckWithRealEncoder(dynamic_cast<const encoders::OnnxEncoder&>(*opened), frame);
  }
}

}  // namespace
}  // namespace flowclas::export_onnx
