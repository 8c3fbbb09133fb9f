#include "train/training_step.h"

#include <stdexcept>
#include <string>

#include "graph/ops/channels.h"

namespace flowclas::train {

template <typename T>
HybridResult<T> ObjectiveOnBatch(const FlowClasModel<T>& model, ObjectiveMode mode,
                                 const HybridObjectiveOptions& options, const Var<T>& mix_features,
                                 const Tensor<uint8_t>& mix_labels, const Var<T>& out_features,
                                 const Tensor<uint8_t>& out_labels, std::mt19937_64* rng,
                                 const CrossProcessSum* ranks) {
  const ModeSpec& spec = SpecOf(mode);
  const Shape& fs = mix_features.shape();
  if (fs.rank() != 4)
    throw std::invalid_argument("ObjectiveOnBatch: mix features must be B x C x h x w, got " +
                                fs.ToString());
  if (spec.projection_head() && !model.has_projection_head())
    throw std::invalid_argument(std::string("ObjectiveOnBatch: mode ") + NameOf(mode) +
                                " needs a model with a projection head");
  if (spec.segmentation_head() && !model.has_segmentation_head())
    throw std::invalid_argument(std::string("ObjectiveOnBatch: mode ") + NameOf(mode) +
                                " needs a model with a segmentation head");
  const int64_t batch = fs[0];
  Var<T> features = mix_features;
  if (spec.uses_outliers) {
    if (!out_features.defined() || out_features.numel() == 0)
      throw std::invalid_argument(std::string("ObjectiveOnBatch: mode ") + NameOf(mode) +
                                  " needs the outlier images' features");
    const Shape& os = out_features.shape();
    if (os.rank() != 4 || os[1] != fs[1] || os[2] != fs[2] || os[3] != fs[3])
      ThrowShapeError("ObjectiveOnBatch", "outlier features must be B' x C x h x w like the mix's",
                      os, fs);
    features = ConcatBatch({mix_features, out_features});
  }
  try {
    const ModelOutput<Var<T>> out = model.Forward(features);
    auto mix_rows = [&](const Var<T>& x) { return spec.uses_outliers ? SliceBatch(x, 0, batch) : x; };
    HybridInputs<T> in;
    in.log_pz = mix_rows(out.log_pz);
    in.logdet = mix_rows(out.logdet);
    in.channels = fs[1];
    in.ranks = ranks;
    in.mix_labels = mix_labels;
    if (spec.uses_outliers) in.out_labels = out_labels;
    if (spec.terms.contrastive) in.projections = model.Project(out.z);
    if (spec.segmentation_head()) in.logits = mix_rows(model.Segment(out.z));
    return HybridObjective(in, spec.terms, options, rng);
  } catch (const NonFiniteError& e) {
    Tape<T>::Current().Clear();  // nothing of this step may reach a Backward
    throw NonFiniteError(std::string(e.what()) + " (objective mode " + NameOf(mode) + ")");
  } catch (...) {
    Tape<T>::Current().Clear();
    throw;
  }
}

#define FLOWCLAS_INSTANTIATE(T)                                                                  \
  template HybridResult<T> ObjectiveOnBatch(const FlowClasModel<T>&, ObjectiveMode,               \
                                            const HybridObjectiveOptions&, const Var<T>&,         \
                                            const Tensor<uint8_t>&, const Var<T>&,                \
                                            const Tensor<uint8_t>&, std::mt19937_64*,          \
                                            const CrossProcessSum*);
FLOWCLAS_FOR_EACH_REAL(FLOWCLAS_INSTANTIATE)
#undef FLOWCLAS_INSTANTIATE

}  // namespace flowclas::train
