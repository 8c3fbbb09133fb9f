#ifndef FLOWCLAS_DEPLOY_SCORING_H_
#define FLOWCLAS_DEPLOY_SCORING_H_

// Scoring one image at its native resolution (shared by flowclas_infer, flowclas_eval and the
// public Detector of include/flowclas/detector.h), as evaluation does (section 6 of the method
// page): pad the image to the encoder's input multiple, encode, compute the per-pixel anomaly score
// at the padded size (bilinear upsampling of the per-token score) and log p_Z per token from one
// flow pass (FlowClasModel::Evaluate), crop the padding away.
//
//   Scorer scorer(model, encoder);
//   ScoredImage s = scorer.Score(rgb);  // s.scores CV_32FC1 at rgb's size; s.log_likelihood
//                                        // per token

#include <memory>
#include <opencv2/core.hpp>
#include <string>

#include "encoders/encoder.h"
#include "layers/flowclas_model.h"

namespace flowclas::deploy {

struct ScoredImage {
  cv::Mat scores;          // CV_32FC1 at the image's size; higher = more anomalous
  cv::Mat log_likelihood;  // CV_32FC1, log p_Z per feature cell (the padded grid)
};

class Scorer {
 public:
  // Checks that the encoder's channels are what the model was trained on.
  Scorer(const FlowClasModel<float>& model, const encoders::Encoder& encoder,
         ScoreFormula formula = ScoreFormula::kOfficial);
  ScoredImage Score(const cv::Mat& rgb) const;

 private:
  const FlowClasModel<float>& model_;
  const encoders::Encoder& encoder_;
  ScoreFormula formula_;
};

// A trained checkpoint ready to score: the model (in evaluation mode), the encoder it was trained
// with (or `encoder_spec` when given) and a Scorer with `formula`. `checkpoint` is one of ours (a
// run folder or checkpoint.bin) or a released FlowCLAS model (a Lightning .ckpt,
// model_io/official_checkpoint.h), which names no encoder: `encoder_spec` is then required.
// Throws std::invalid_argument / std::runtime_error naming the checkpoint at fault (missing,
// unreadable, storing no encoder when none is given), the encoder spec, or the encoder's
// mismatch with the model; the messages are in the library's words, which the binaries prefix
// with their flags' names where a flag is at fault.
class TrainedScorer {
 public:
  TrainedScorer(const std::string& checkpoint, const std::string& encoder_spec,
                ScoreFormula formula);
  const Scorer& scorer() const { return *scorer_; }
  const FlowClasModel<float>& model() const { return *model_; }
  const encoders::Encoder& encoder() const { return *encoder_; }
  const std::string& checkpoint_path() const { return checkpoint_path_; }

 private:
  std::string checkpoint_path_;
  std::unique_ptr<FlowClasModel<float>> model_;
  std::unique_ptr<encoders::Encoder> encoder_;
  std::unique_ptr<Scorer> scorer_;
};

// The masks of image `name` under `root`: the folder <root>/<name> or the instance map
// <root>/<name>.png; "" when root is empty (use the built-in segmenter). Throws when neither exists.
std::string MaskPathFor(const std::string& root, const std::string& name);

}  // namespace flowclas::deploy

#endif  // FLOWCLAS_DEPLOY_SCORING_H_
