#include "model_io/run_folder.h"

#include <chrono>
#include <ctime>
#include <filesystem>
#include <stdexcept>
#include <utility>

#include "graph/atomic_file.h"

namespace flowclas::model_io {

namespace fs = std::filesystem;

RunFolder RunFolder::Create(const std::string& dir, const std::string& root,
                            const std::string& tag) {
  fs::path path;
  if (!dir.empty()) {
    path = dir;
  } else {
    const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
    char stamp[32];
    std::strftime(stamp, sizeof(stamp), "%Y%m%d-%H%M%S", std::localtime(&now));
    path = fs::path(root) / (std::string(stamp) + "-" + tag);
    for (int k = 2; fs::exists(path); ++k)  // two runs in one second
      path = fs::path(root) / (std::string(stamp) + "-" + tag + "-" + std::to_string(k));
  }
  std::error_code ec;
  fs::create_directories(path, ec);
  if (ec)
    throw std::runtime_error(path.string() + ": cannot create the run folder: " + ec.message());
  if (dir.empty()) {
    const fs::path latest = fs::path(root) / "latest";
    fs::remove(latest, ec);
    fs::create_directory_symlink(path.filename(), latest, ec);  // best effort: not fatal
  }
  return RunFolder(path.string());
}

RunFolder RunFolder::Of(const std::string& run_or_checkpoint) {
  if (run_or_checkpoint.empty())
    throw std::invalid_argument("no run folder or checkpoint file given");
  if (fs::is_directory(run_or_checkpoint)) return RunFolder(run_or_checkpoint);
  return RunFolder(fs::path(run_or_checkpoint).parent_path().string(), run_or_checkpoint);
}

RunFolder::RunFolder(std::string dir)
    : dir_(std::move(dir)), checkpoint_((fs::path(dir_) / "checkpoint.bin").string()) {}

RunFolder::RunFolder(std::string dir, std::string checkpoint)
    : dir_(std::move(dir)), checkpoint_(std::move(checkpoint)) {}

std::string RunFolder::config() const { return (fs::path(dir_) / "config.json").string(); }
std::string RunFolder::log() const { return (fs::path(dir_) / "log.jsonl").string(); }
std::string RunFolder::eval_dir() const { return (fs::path(dir_) / "eval").string(); }
std::string RunFolder::infer_dir() const { return (fs::path(dir_) / "infer").string(); }
std::string RunFolder::curves() const { return (fs::path(dir_) / "curves.png").string(); }

void WriteJsonFile(const std::string& path, const nlohmann::json& value) {
  WriteFileAtomically(path, value.dump(2) + "\n");
}

nlohmann::json ReadJsonFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open (missing or unreadable)");
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(path + ": not valid JSON: " + e.what());
  }
}

JsonlLog::JsonlLog(const std::string& path) : path_(path), out_(path, std::ios::app) {
  if (!out_) throw std::runtime_error(path + ": cannot open the log for appending");
}

void JsonlLog::Write(const nlohmann::json& record) {
  out_ << record.dump() << "\n";
  out_.flush();
  if (!out_) throw std::runtime_error(path_ + ": log write failed");
}

}  // namespace flowclas::model_io
