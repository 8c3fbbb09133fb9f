// flowclas_export: a trained run's scoring path after the encoder as an ONNX file.
//
//   flowclas_export --checkpoint=runs/latest --out=model.onnx --height=256 --width=512
//
// The graph (export/onnx_export.h) scores one image of --height x --width, padded up to the
// encoder's input multiple as flowclas_infer pads: it gives the anomaly score at the padded size
// and log p_Z per feature cell. With an ONNX encoder (the OpenCV DNN ones, encoders/descriptions/)
// and
// --chain_encoder its graph is put in front and the input is the image's pixel values; otherwise
// the input is the encoder's features. Prints the file's path; the shapes and size go to stderr.

#include <gflags/gflags.h>

#include <filesystem>
#include <fstream>
#include <iostream>

#include "apps/app_main.h"
#include "apps/enum_flag.h"
#include "deploy/scoring.h"
#include "encoders/encoder.h"
#include "encoders/onnx_encoder.h"
#include "export/onnx_export.h"

DEFINE_string(checkpoint, "", "run folder or checkpoint.bin from flowclas_train (required)");
DEFINE_string(out, "", "the ONNX file to write (required)");
DEFINE_string(encoder, "", "encoder spec; empty: the one the checkpoint was trained with");
DEFINE_string(formula, "official",
              "score: official 1 - exp(mean(-u^2/2 - log sigma)) | paper | "
              "density (with the flow's log-det)");
DEFINE_bool(chain_encoder, true,
            "put the encoder's ONNX graph in front when it has one; "
            "otherwise (or false) the graph's input is the encoder's features");
DEFINE_int32(height, 256, "image height the graph scores (padded up to the encoder's multiple)");
DEFINE_int32(width, 512, "image width the graph scores (padded up to the encoder's multiple)");

namespace flowclas::apps {
namespace {

const AppInfo kInfo = {"flowclas_export",
                       "the scoring path after the encoder of a trained FlowCLAS checkpoint as "
                       "an ONNX graph (features in; score and log-likelihood out)",
                       {{"input", {"checkpoint", "encoder", "formula", "chain_encoder"}},
                        {"output", {"out", "height", "width"}}}};

int Run() {
  if (FLAGS_checkpoint.empty())
    throw std::invalid_argument("--checkpoint is required (a run folder or checkpoint.bin)");
  if (FLAGS_out.empty()) throw std::invalid_argument("--out is required (the .onnx file to write)");
  if (FLAGS_height <= 0 || FLAGS_width <= 0)
    throw std::invalid_argument("--height and --width must be positive");
  const ScoreFormula formula = EnumFlag<ScoreFormula>("formula", FLAGS_formula);
  const deploy::TrainedScorer trained(FLAGS_checkpoint, FLAGS_encoder, formula);
  const encoders::Encoder& encoder = trained.encoder();
  const cv::Size image(FLAGS_width, FLAGS_height);
  const cv::Size padded = encoders::PaddedSize(image, encoder.input_multiple());
  const cv::Size features = encoder.FeatureSize(image);
  onnx::ModelProto m =
      export_onnx::ScoringModel(trained.model(), {.feature_height = features.height,
                                                  .feature_width = features.width,
                                                  .image_height = padded.height,
                                                  .image_width = padded.width,
                                                  .formula = formula});
  const auto* onnx_encoder = dynamic_cast<const encoders::OnnxEncoder*>(&encoder);
  const bool chained = FLAGS_chain_encoder && onnx_encoder;
  if (chained) {
    export_onnx::EncoderGraph e{.tap = onnx_encoder->tap_name(),
                                .scale = onnx_encoder->input_scale(),
                                .offset = onnx_encoder->input_offset()};
    std::ifstream in(onnx_encoder->model_path(), std::ios::binary);
    if (!e.model.ParseFromIstream(&in))
      throw std::runtime_error(onnx_encoder->model_path() + ": not an ONNX model");
    m = export_onnx::ChainEncoder(e, m, padded.height, padded.width);
  }
  export_onnx::WriteOnnx(m, FLAGS_out);
  std::cerr << "flowclas_export: "
            << (chained ? "image 1 x 3 x " + std::to_string(padded.height) + " x " +
                              std::to_string(padded.width) + " -> "
                        : std::string())
            << encoder.name() << " features 1 x " << encoder.channels() << " x " << features.height
            << " x " << features.width << " -> score 1 x 1 x " << padded.height << " x "
            << padded.width << ", " << std::filesystem::file_size(FLAGS_out) << " bytes\n";
  std::cout << FLAGS_out << "\n";
  return 0;
}

}  // namespace
}  // namespace flowclas::apps

int main(int argc, char** argv) {
  return flowclas::apps::AppMain(argc, argv, flowclas::apps::kInfo, flowclas::apps::Run);
}
