#ifndef FLOWCLAS_MODEL_IO_ARCHITECTURE_H_
#define FLOWCLAS_MODEL_IO_ARCHITECTURE_H_

// The model's architecture as a checkpoint records it ("config.model", a JSON object) and as a
// run's config.json holds it under "model": channels, blocks, subnet, clamp, clamp_kind,
// projection_channels, num_classes, seed (the permutations' and the subnets' draws), when it is
// not the LayerNorm every older run had, input_norm, and when the flow is not the official one of
// blocks / subnet / clamp, flow: its canonical spec (layers/flow_spec.h), which a named flow such
// as glow expands to with those three. Strict both ways (model_io/json_fields.h).

#include <nlohmann/json.hpp>
#include <string>

#include "graph/archive.h"
#include "layers/flowclas_model.h"
#include "model_io/json_fields.h"

namespace flowclas::model_io {

// The field list, for the run configuration that nests it (V: JsonFieldWriter or JsonFieldReader).
template <typename V>
void ArchitectureFields(V& v, FlowClasModelOptions& m) {
  v("channels", m.flow.channels);
  v("blocks", m.flow.blocks);
  v("subnet", m.flow.subnet);
  v("clamp", m.flow.coupling.clamp);
  v("clamp_kind", m.flow.coupling.clamp_kind);
  v("projection_channels", m.projection_channels);
  v("num_classes", m.num_classes);
  v("seed", m.flow.seed);
  v.Added("input_norm", m.input_norm, InputNorm::kLayerNorm);
  // The flow spec (layers/flow_spec.h, canonical); absent: the official flow of blocks, subnet
  // and clamp, as in every run before flows were data.
  v.Added("flow", m.flow.spec, std::string());
}

nlohmann::json ArchitectureJson(const FlowClasModelOptions& model);
// Throws ConfigError naming `source`.
FlowClasModelOptions ArchitectureFromJson(const nlohmann::json& json, const std::string& source);
// The architecture of one of our checkpoints; throws ArchiveError naming the file.
FlowClasModelOptions ArchitectureFromCheckpoint(const Archive& checkpoint);

}  // namespace flowclas::model_io

#endif  // FLOWCLAS_MODEL_IO_ARCHITECTURE_H_
