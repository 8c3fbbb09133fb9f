#include "model_io/checkpoint.h"

#include "model_io/architecture.h"
#include "model_io/official_checkpoint.h"

namespace flowclas::model_io {

std::unique_ptr<FlowClasModel<float>> ModelFromCheckpoint(const Archive& checkpoint) {
  auto model = std::make_unique<FlowClasModel<float>>(ArchitectureFromCheckpoint(checkpoint));
  model->Load(checkpoint.Sub("model"));
  model->set_training(false);
  return model;
}

namespace {
constexpr char kEncoderKey[] = "config.encoder";
}  // namespace

void RecordEncoder(const std::string& encoder_spec, Archive* checkpoint) {
  checkpoint->PutString(kEncoderKey, encoder_spec);
}

LoadedModel LoadModel(const std::string& checkpoint_path) {
  LoadedModel out;
  if (IsTorchCheckpoint(checkpoint_path)) {
    out.model = ModelFromOfficialCheckpoint(checkpoint_path);
    out.official = true;
    return out;
  }
  const Archive archive = Archive::Load(checkpoint_path);
  out.model = ModelFromCheckpoint(archive);
  if (archive.Has(kEncoderKey)) out.encoder = archive.GetString(kEncoderKey);
  return out;
}

}  // namespace flowclas::model_io
