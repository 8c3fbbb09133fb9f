#ifndef FLOWCLAS_MODEL_IO_CHECKPOINT_H_
#define FLOWCLAS_MODEL_IO_CHECKPOINT_H_

// A trained model from a file, for scoring: one of our checkpoints (flowclas_train's
// checkpoint.bin, graph/archive.h) or a released FlowCLAS model (a PyTorch Lightning .ckpt,
// model_io/official_checkpoint.h), told apart by the file's first bytes.
//
//   LoadedModel m = LoadModel(RunFolder::Of("runs/latest").checkpoint());
//   m.model->AnomalyScore(features, h, w);   // in evaluation mode
//   m.encoder                                // the spec it was trained with; empty for a .ckpt
//
// Our checkpoint holds, beside the training state the Trainer reads back (train/trainer.h):
//   model.*          every parameter and buffer (FlowClasModel::Save)
//   config.model     the architecture (model_io/architecture.h)
//   config.encoder   the encoder spec the run encoded with (encoders/encoder_factory.h)

#include <memory>
#include <string>

#include "graph/archive.h"
#include "layers/flowclas_model.h"

namespace flowclas::model_io {

// Builds the model one of our checkpoints describes and loads it, in evaluation mode. Throws
// ArchiveError naming the file.
std::unique_ptr<FlowClasModel<float>> ModelFromCheckpoint(const Archive& checkpoint);

// Records the encoder spec a model was trained on, for LoadModel (config.encoder).
void RecordEncoder(const std::string& encoder_spec, Archive* checkpoint);

struct LoadedModel {
  std::unique_ptr<FlowClasModel<float>> model;  // in evaluation mode
  std::string encoder;    // the stored encoder spec; empty when the file names none (a .ckpt)
  bool official = false;  // a released FlowCLAS model
};

// Either kind of file. Throws ArchiveError / TensorFileError naming the file.
LoadedModel LoadModel(const std::string& checkpoint_path);

}  // namespace flowclas::model_io

#endif  // FLOWCLAS_MODEL_IO_CHECKPOINT_H_
