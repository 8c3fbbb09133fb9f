#ifndef FLOWCLAS_TRAIN_RUN_FOLDER_H_
#define FLOWCLAS_TRAIN_RUN_FOLDER_H_

// Where a run writes: one folder per run, with its resolved configuration, a JSONL log and the
// checkpoints.
//
//   runs/20261213-211500-synthetic/
//     config.json        every setting the run used (train/run_config.h), and the flags
//                        of the command that started it
//     log.jsonl          one JSON object per logged step
//     checkpoint.bin     model + optimizer + step + RNG state (written atomically)
//   runs/latest -> 20261213-211500-synthetic
//
// JsonlLog appends and flushes each line, so a killed run keeps every line it wrote.

#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

namespace flowclas::train {

// Creates `dir`, or when empty a new folder runs/<date>-<time>-<tag> under `root`, and points
// <root>/latest at it. Returns the folder. Throws std::runtime_error naming the path on failure.
std::string MakeRunFolder(const std::string& dir, const std::string& root, const std::string& tag);

// Writes `value` (pretty-printed) to `path` atomically (graph/atomic_file.h).
void WriteJsonFile(const std::string& path, const nlohmann::json& value);
nlohmann::json ReadJsonFile(const std::string& path);

class JsonlLog {
 public:
  explicit JsonlLog(const std::string& path);  // appends
  void Write(const nlohmann::json& record);

 private:
  std::string path_;
  std::ofstream out_;
};

}  // namespace flowclas::train

#endif  // FLOWCLAS_TRAIN_RUN_FOLDER_H_
