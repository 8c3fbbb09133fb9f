#ifndef FLOWCLAS_TESTS_TINY_RUN_H_
#define FLOWCLAS_TESTS_TINY_RUN_H_

// The tests' tiny run: 4 steps of the built-in encoder on 64 x 128 synthetic scenes, batch 2,
// 2 flow blocks of the residual subnet (so the couplings' last convs are no longer zero).
//   TinyRunConfig()   its configuration, for the tests that train (checkpoint every 4 steps);
//   TinyTrainedRun()  its run folder, for the tests that load one (the Detector, the ONNX
//                     export): trained once per test process, in a folder of its own under
//                     TempDir() (ctest -j runs a binary's tests as concurrent processes),
//                     removed at exit.

#include <unistd.h>
#include <filesystem>
#include <string>

#include "train/training_run.h"

namespace flowclas::testing {

inline train::RunConfig TinyRunConfig() {
  train::RunConfig c;
  c.data.inliers = "synthetic,size=8,height=64,width=128:train";
  c.data.outliers = "synthetic,size=8,height=64,width=128";
  c.data.loader.batch_size = 2;
  c.data.loader.mix.height = 64;
  c.data.loader.mix.width = 128;
  c.trainer.model.flow.blocks = 2;
  c.trainer.model.projection_channels = 8;
  c.trainer.objective.alpha = 1e-4;
  c.trainer.schedule = {.max_lr = 1e-3, .total_steps = 4};
  c.checkpoint_every = 4;
  return c;
}

inline const std::string& TinyTrainedRun() {
  struct RunFolder {
    ~RunFolder() { std::filesystem::remove_all(path); }
    std::string path;
  };
  static const RunFolder dir{[] {
    train::RunConfig c = TinyRunConfig();
    const train::RunInputs inputs = train::OpenRunInputs(c.data);
    train::ResolveRunConfig(&c, inputs, {});
    const std::string out = ::testing::TempDir() + "/flowclas_tiny_run_" + std::to_string(getpid());
    std::filesystem::remove_all(out);
    std::filesystem::create_directories(out);
    train::TrainingRun(c, inputs, out).Train();
    return out;
  }()};
  return dir.path;
}

}  // namespace flowclas::testing

#endif  // FLOWCLAS_TESTS_TINY_RUN_H_
