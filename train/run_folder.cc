#include "train/run_folder.h"

#include <chrono>
#include <ctime>
#include <filesystem>
#include <stdexcept>

#include "graph/atomic_file.h"

namespace flowclas::train {

namespace fs = std::filesystem;

std::string MakeRunFolder(const std::string& dir, const std::string& root, const std::string& tag) {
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
  if (ec) throw std::runtime_error(path.string() + ": cannot create the run folder: " + ec.message());
  if (dir.empty()) {
    const fs::path latest = fs::path(root) / "latest";
    fs::remove(latest, ec);
    fs::create_directory_symlink(path.filename(), latest, ec);  // best effort: not fatal
  }
  return path.string();
}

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

}  // namespace flowclas::train
