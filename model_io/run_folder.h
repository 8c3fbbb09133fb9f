#ifndef FLOWCLAS_MODEL_IO_RUN_FOLDER_H_
#define FLOWCLAS_MODEL_IO_RUN_FOLDER_H_

// A run folder: where a training run writes, and what the scoring and evaluation programs read.
// RunFolder is the one place that spells its layout:
//
//   runs/20261213-211500-synthetic/
//     config.json        every setting the run used (train/run_config.h), and the flags
//                        of the command that started it
//     log.jsonl          one JSON object per logged step
//     checkpoint.bin     model + optimizer + step + RNG state (written atomically)
//     eval/              flowclas_eval's outputs (metrics, curves, examples)
//     infer/             flowclas_infer's outputs
//     curves.png         flowclas_curves' figure
//   runs/latest -> 20261213-211500-synthetic
//
// Programs take "a run folder or a checkpoint file" wherever they read a model: RunFolder::Of
// resolves either to the folder and its checkpoint (a file's folder is the one it sits in, so a
// released .ckpt's outputs land beside it).
//
//   RunFolder run = RunFolder::Create("", "runs", "synthetic");   // a new runs/<date>-<time>-...
//   WriteJsonFile(run.config(), json);
//   RunFolder again = RunFolder::Of("runs/latest");                 // again.checkpoint()
//
// JsonlLog appends and flushes each line, so a killed run keeps every line it wrote.

#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

namespace flowclas::model_io {

class RunFolder {
 public:
  // Creates `dir`, or when empty a new folder <root>/<date>-<time>-<tag> (with -2, -3, ... when
  // two runs start in one second), and points <root>/latest at it. Throws std::runtime_error
  // naming the path when it cannot be created.
  static RunFolder Create(const std::string& dir, const std::string& root, const std::string& tag);
  // `run_or_checkpoint`: a run folder (its checkpoint is checkpoint.bin) or a checkpoint file
  // (ours or a released .ckpt; its folder is the file's). Throws std::invalid_argument when empty.
  // Nothing is read: a missing checkpoint is the loader's error, naming the file.
  static RunFolder Of(const std::string& run_or_checkpoint);
  // The folder `dir` (created or not) with its checkpoint.bin.
  explicit RunFolder(std::string dir);

  const std::string& dir() const { return dir_; }
  const std::string& checkpoint() const { return checkpoint_; }
  std::string config() const;     // config.json
  std::string log() const;        // log.jsonl
  std::string eval_dir() const;   // eval/
  std::string infer_dir() const;  // infer/
  std::string curves() const;     // curves.png

 private:
  RunFolder(std::string dir, std::string checkpoint);
  std::string dir_;
  std::string checkpoint_;
};

// Writes `value` (pretty-printed) to `path` atomically (graph/atomic_file.h).
void WriteJsonFile(const std::string& path, const nlohmann::json& value);
// Throws std::runtime_error naming the file when it is missing, unreadable or not JSON.
nlohmann::json ReadJsonFile(const std::string& path);

class JsonlLog {
 public:
  explicit JsonlLog(const std::string& path);  // appends
  void Write(const nlohmann::json& record);

 private:
  std::string path_;
  std::ofstream out_;
};

}  // namespace flowclas::model_io

#endif  // FLOWCLAS_MODEL_IO_RUN_FOLDER_H_
