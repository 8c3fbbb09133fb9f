#include "data/folder_dataset.h"

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace flowclas::data {

namespace fs = std::filesystem;

std::vector<FileEntry> PairByStem(const std::string& images_dir, const std::string& labels_dir,
                                  const std::vector<std::string>& label_suffixes,
                                  const std::string& what) {
  std::vector<FileEntry> entries;
  for (const std::string& path : ListFiles(images_dir)) {
    std::string ext = fs::path(path).extension().string();
    for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (ext != ".png" && ext != ".jpg" && ext != ".jpeg" && ext != ".webp") continue;
    const std::string stem = fs::path(path).stem().string();
    std::string label;
    for (const std::string& suffix : label_suffixes) {
      const std::string candidate = (fs::path(labels_dir) / (stem + suffix)).string();
      if (fs::exists(candidate)) {
        label = candidate;
        break;
      }
    }
    if (label.empty())
      throw std::runtime_error(what + ": missing label " +
                               (fs::path(labels_dir) / (stem + label_suffixes.front())).string() +
                               " for image " + path);
    entries.push_back({path, label, stem});
  }
  return entries;
}

std::unique_ptr<Dataset> OpenFolderDataset(const std::string& dir) {
  const std::string hint = "expected images/, labels/ and dataset.json";
  RequireDirectory(dir, "folder", hint);
  RequireDirectory((fs::path(dir) / "images").string(), "folder", hint);
  RequireDirectory((fs::path(dir) / "labels").string(), "folder", hint);
  const std::string json_path = (fs::path(dir) / "dataset.json").string();
  std::ifstream in(json_path);
  if (!in) throw std::runtime_error(json_path + ": cannot open (" + hint + ")");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(json_path + ": malformed JSON: " + e.what());
  }
  auto fail = [&](const std::string& what) { throw std::runtime_error(json_path + ": " + what); };
  if (!j.is_object() || !j.contains("kind") || !j["kind"].is_string())
    fail("needs a \"kind\" of \"semantic\" or \"anomaly\"");
  const std::string kind = j["kind"];
  LabelKind label_kind;
  int num_classes = 2;
  if (kind == "semantic") {
    label_kind = LabelKind::kSemantic;
    if (!j.contains("num_classes") || !j["num_classes"].is_number_integer())
      fail("a semantic set needs an integer \"num_classes\"");
    num_classes = j["num_classes"];
    if (num_classes < 1 || num_classes > 254) fail("num_classes must be in 1..254");
  } else if (kind == "anomaly") {
    label_kind = LabelKind::kAnomaly;
  } else {
    fail("unknown kind \"" + kind + "\" (semantic or anomaly)");
  }
  auto legal = [&](int v) {
    if (v == kVoidLabel) return true;
    return label_kind == LabelKind::kSemantic ? (v >= 0 && v < num_classes) : (v == 0 || v == 1);
  };
  LabelLut lut;
  if (j.contains("values")) {
    if (!j["values"].is_object()) fail("\"values\" must be an object {\"stored\": project}");
    for (const auto& [key, value] : j["values"].items()) {
      int from = -1;
      try {
        size_t used = 0;
        from = std::stoi(key, &used);
        if (used != key.size()) from = -1;
      } catch (const std::exception&) {
      }
      if (from < 0 || from > 255) fail("\"values\" key \"" + key + "\" is not a value 0..255");
      if (!value.is_number_integer() || !legal(value.get<int>()))
        fail("\"values\"[\"" + key + "\"] is not a legal " + kind + " label");
      lut.Map(from, value.get<int>());
    }
  } else {
    lut = label_kind == LabelKind::kSemantic ? LabelLut::Range(num_classes, {kVoidLabel})
                                             : LabelLut::Identity({0, 1, kVoidLabel});
  }
  auto entries = PairByStem((fs::path(dir) / "images").string(),
                            (fs::path(dir) / "labels").string(), {".png"}, "folder " + dir);
  return std::make_unique<FileListDataset>(std::move(entries), lut, label_kind, num_classes,
                                           "folder (" + kind + ") " + dir);
}

}  // namespace flowclas::data
