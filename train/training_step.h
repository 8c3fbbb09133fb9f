#ifndef FLOWCLAS_TRAIN_TRAINING_STEP_H_
#define FLOWCLAS_TRAIN_TRAINING_STEP_H_

// The forward half of a training step: the model on one batch, its outputs handed to the losses.
//
//   features = mode uses x_out ? [mix; out] : mix          (stacked along the batch)
//   z, logdet, log_pz = model(features)
//   HybridObjective(log_pz and logdet of the mix rows, Project(z) of all rows,
//                   Segment(z) of the mix rows, labels)    (losses/hybrid_objective.h)
//
// Which inputs and terms a mode uses comes from its row of train/mode_spec.h. This function owns
// the thread's tape for the step: when a term is not finite it clears the tape before the
// NonFiniteError ("L_con is NaN (objective mode full)") leaves, so no Backward can run on it.
//
//   HybridResult<float> r = ObjectiveOnBatch(model, ObjectiveMode::kFull, {}, mix, mix_labels,
//                                            out, out_labels, &rng);
//   Backward(r.loss);

#include <random>

#include "layers/flowclas_model.h"
#include "losses/hybrid_objective.h"
#include "train/mode_spec.h"

namespace flowclas::train {

// mix_features B x C x h x w and out_features B' x C x h x w (constants: the frozen encoder's);
// labels at image resolution. The outlier inputs may be empty for modes without x_out. Throws
// std::invalid_argument when an input the mode needs is missing or when the model's heads do not
// fit the mode, NonFiniteError on a non-finite term. `ranks`: the sum over the ranks of a
// data-parallel run (HybridInputs::ranks); null in one process.
template <typename T>
HybridResult<T> ObjectiveOnBatch(const FlowClasModel<T>& model, ObjectiveMode mode,
                                 const HybridObjectiveOptions& options, const Var<T>& mix_features,
                                 const Tensor<uint8_t>& mix_labels, const Var<T>& out_features,
                                 const Tensor<uint8_t>& out_labels, std::mt19937_64* rng,
                                 const CrossProcessSum* ranks = nullptr);

}  // namespace flowclas::train

#endif  // FLOWCLAS_TRAIN_TRAINING_STEP_H_
