#ifndef FLOWCLAS_APPS_RUN_FOLDER_H_
#define FLOWCLAS_APPS_RUN_FOLDER_H_

// Where a run writes: one folder per run, with its resolved configuration, a JSONL log and the
// checkpoints.
//
//   runs/20261213-211500-synthetic/
//     config.json        every setting the run used (flags resolved with presets and defaults)
//     log.jsonl          one JSON object per logged step
//     checkpoint.bin     model + optimizer + step + RNG state (written atomically)
//   runs/latest -> 20261213-211500-synthetic
//
// JsonlLog appends and flushes each line, so a killed run keeps every line it wrote.

#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

namespace flowclas::apps {

// Creates `dir`, or when empty a new folder runs/<date>-<time>-<tag> under `root`, and points
// <root>/latest at it. Returns the folder. Throws std::runtime_error naming the path on failure.
std::string MakeRunFolder(const std::string& dir, const std::string& root, const std::string& tag);

// Writes `value` (pretty-printed) to `path` atomically (temporary file + rename).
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

}  // namespace flowclas::apps

#endif  // FLOWCLAS_APPS_RUN_FOLDER_H_
