#include "deploy/scoring.h"

#include <filesystem>
#include <stdexcept>

#include "encoders/encoder_factory.h"
#include "model_io/checkpoint.h"
#include "model_io/run_folder.h"

namespace flowclas::deploy {

Scorer::Scorer(const FlowClasModel<float>& model, const encoders::Encoder& encoder,
               ScoreFormula formula)
    : model_(model), encoder_(encoder), formula_(formula) {
  if (encoder.channels() != model.options().flow.channels)
    throw std::invalid_argument("encoder " + encoder.name() + " gives " +
                                std::to_string(encoder.channels()) +
                                " channels, the model was trained on " +
                                std::to_string(model.options().flow.channels));
}

ScoredImage Scorer::Score(const cv::Mat& rgb) const {
  const encoders::Padding pad = encoders::PaddingToMultiple(rgb.size(), encoder_.input_multiple());
  const cv::Mat padded = encoders::PadImage(rgb, pad);
  const Tensor<float> features = encoder_.Encode({padded});
  const Evaluation<float> e = model_.Evaluate(features, padded.rows, padded.cols, formula_);
  const Tensor<float>& ll = e.log_likelihood;
  ScoredImage out;
  const cv::Mat full(padded.rows, padded.cols, CV_32FC1, const_cast<float*>(e.score.data()));
  out.scores = full(pad.ContentRect(rgb.size())).clone();
  out.log_likelihood =
      cv::Mat(static_cast<int>(ll.dim(2)), static_cast<int>(ll.dim(3)), CV_32FC1,
              const_cast<float*>(ll.data()))
          .clone();
  return out;
}

TrainedScorer::TrainedScorer(const std::string& checkpoint, const std::string& encoder_spec,
                             ScoreFormula formula)
    : checkpoint_path_(model_io::RunFolder::Of(checkpoint).checkpoint()) {
  model_io::LoadedModel loaded = model_io::LoadModel(checkpoint_path_);
  const std::string spec = encoder_spec.empty() ? loaded.encoder : encoder_spec;
  if (spec.empty())
    throw std::invalid_argument(
        checkpoint_path_ +
        (loaded.official
             ? ": an official FlowCLAS checkpoint stores no encoder; an encoder spec is required "
               "(the paper's: dinov2:vitl14:dinov2_vitl14_pretrain.pth,rein=rein_dinov2l_city.pth)"
             : ": names no encoder; an encoder spec is required"));
  model_ = std::move(loaded.model);
  encoder_ = encoders::OpenEncoder(spec);
  scorer_ = std::make_unique<Scorer>(*model_, *encoder_, formula);
}

std::string MaskPathFor(const std::string& root, const std::string& name) {
  if (root.empty()) return "";
  const std::filesystem::path dir = std::filesystem::path(root) / name;
  if (std::filesystem::is_directory(dir)) return dir.string();
  const std::string png = dir.string() + ".png";
  if (std::filesystem::is_regular_file(png)) return png;
  throw std::invalid_argument(root + ": no masks for image '" + name + "' (expected " +
                              dir.string() + "/ or " + png + ")");
}

}  // namespace flowclas::deploy
