#include "eval/mask_io.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "data/image_io.h"

namespace flowclas::eval {

namespace fs = std::filesystem;

namespace {

[[noreturn]] void Fail(const std::string& path, const std::string& what) {
  throw std::runtime_error(path + ": " + what);
}

// data/image_io.h's checks (format by content, truncation, the declared-size limit before any
// allocation), then the mask's own conventions.
cv::Mat ReadGray(const std::string& path, bool allow_16bit) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) Fail(path, "mask file does not exist");
  const cv::Mat m = data::ReadUnchanged(path);
  if (m.channels() != 1) {
    Fail(path,
         "mask must be single-channel gray, it has " + std::to_string(m.channels()) + " channels");
  }
  if (m.depth() == CV_16U && !allow_16bit) Fail(path, "binary mask must be 8-bit, it is 16-bit");
  if (m.depth() != CV_8U && m.depth() != CV_16U) Fail(path, "mask must be 8- or 16-bit");
  return m;
}

nlohmann::json ReadJson(const std::string& path) {
  std::ifstream in(path);
  if (!in) Fail(path, "cannot open");
  try {
    return nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    Fail(path, std::string("invalid JSON: ") + e.what());
  }
}

double ReadIou(const nlohmann::json& entry, const std::string& path) {
  if (!entry.contains("predicted_iou") || !entry["predicted_iou"].is_number()) {
    Fail(path, "entry " + entry.dump() + " has no numeric \"predicted_iou\"");
  }
  return entry["predicted_iou"].get<double>();
}

// file -> predicted IoU from masks.json or masks.csv; empty when neither exists.
std::map<std::string, double> ReadFolderMetadata(const fs::path& dir, std::string* meta_path) {
  std::map<std::string, double> iou;
  const fs::path json_path = dir / "masks.json";
  const fs::path csv_path = dir / "masks.csv";
  std::error_code ec;
  if (fs::exists(json_path, ec)) {
    *meta_path = json_path.string();
    const nlohmann::json j = ReadJson(*meta_path);
    if (!j.contains("masks") || !j["masks"].is_array()) Fail(*meta_path, "needs a \"masks\" array");
    for (const auto& e : j["masks"]) {
      if (!e.contains("file") || !e["file"].is_string()) {
        Fail(*meta_path, "entry " + e.dump() + " has no \"file\" string");
      }
      iou[e["file"].get<std::string>()] = ReadIou(e, *meta_path);
    }
  } else if (fs::exists(csv_path, ec)) {
    *meta_path = csv_path.string();
    std::ifstream in(*meta_path);
    if (!in) Fail(*meta_path, "cannot open");
    std::string line;
    int line_no = 0;
    while (std::getline(in, line)) {
      ++line_no;
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.empty()) continue;
      if (line_no == 1) {
        if (line != "file,predicted_iou") {
          Fail(*meta_path, "first line must be the header \"file,predicted_iou\"");
        }
        continue;
      }
      const size_t comma = line.find(',');
      try {
        if (comma == std::string::npos) throw std::invalid_argument("no comma");
        size_t used = 0;
        const std::string value = line.substr(comma + 1);
        const double v = std::stod(value, &used);
        if (used != value.size()) throw std::invalid_argument("trailing characters");
        iou[line.substr(0, comma)] = v;
      } catch (const std::exception&) {
        Fail(*meta_path,
             "line " + std::to_string(line_no) + " \"" + line + "\" is not <file>,<predicted_iou>");
      }
    }
  }
  return iou;
}

void CheckSameSize(const std::vector<ScoreMask>& masks, const ScoreMask& m) {
  if (!masks.empty() && masks.front().mask.size() != m.mask.size()) {
    std::ostringstream msg;
    msg << "mask is " << m.mask.cols << "x" << m.mask.rows << " but " << masks.front().source
        << " is " << masks.front().mask.cols << "x" << masks.front().mask.rows;
    Fail(m.source, msg.str());
  }
}

}  // namespace

std::vector<ScoreMask> ReadMaskFolder(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) Fail(dir, "mask folder does not exist");
  std::vector<std::string> pngs;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.is_regular_file() && entry.path().extension() == ".png") {
      pngs.push_back(entry.path().filename().string());
    }
  }
  std::sort(pngs.begin(), pngs.end());
  std::string meta_path;
  const std::map<std::string, double> iou = ReadFolderMetadata(dir, &meta_path);
  if (!meta_path.empty()) {
    const std::set<std::string> listed_set(pngs.begin(), pngs.end());
    for (const std::string& f : pngs) {
      if (!iou.count(f)) Fail(meta_path, "does not list mask " + f + " (every PNG needs an IoU)");
    }
    for (const auto& [f, v] : iou) {
      if (!listed_set.count(f))
        Fail((fs::path(dir) / f).string(), "listed in " + meta_path + " but missing");
    }
  }
  std::vector<ScoreMask> masks;
  for (const std::string& f : pngs) {
    ScoreMask m;
    m.source = (fs::path(dir) / f).string();
    const cv::Mat raw = ReadGray(m.source, /*allow_16bit=*/false);
    m.mask = raw != 0;
    m.predicted_iou = meta_path.empty() ? 1.0 : iou.at(f);
    CheckSameSize(masks, m);
    masks.push_back(std::move(m));
  }
  return masks;
}

std::vector<ScoreMask> ReadInstanceMap(const std::string& png_path) {
  const cv::Mat ids = ReadGray(png_path, /*allow_16bit=*/true);
  cv::Mat ids32;
  ids.convertTo(ids32, CV_32S);
  std::set<int> present;
  for (int r = 0; r < ids32.rows; ++r) {
    const int* p = ids32.ptr<int>(r);
    for (int c = 0; c < ids32.cols; ++c) {
      if (p[c] != 0) present.insert(p[c]);
    }
  }
  std::map<int, double> iou;
  const std::string json_path = fs::path(png_path).replace_extension(".json").string();
  std::error_code ec;
  const bool have_json = fs::exists(json_path, ec);
  if (have_json) {
    const nlohmann::json j = ReadJson(json_path);
    if (!j.contains("instances") || !j["instances"].is_array()) {
      Fail(json_path, "needs an \"instances\" array");
    }
    for (const auto& e : j["instances"]) {
      if (!e.contains("id") || !e["id"].is_number_integer()) {
        Fail(json_path, "entry " + e.dump() + " has no integer \"id\"");
      }
      iou[e["id"].get<int>()] = ReadIou(e, json_path);
    }
    for (int id : present) {
      if (!iou.count(id)) {
        Fail(json_path,
             "has no predicted_iou for instance id " + std::to_string(id) + " of " + png_path);
      }
    }
  }
  std::vector<ScoreMask> masks;
  for (int id : present) {
    ScoreMask m;
    m.source = png_path + " (id " + std::to_string(id) + ")";
    m.mask = ids32 == id;
    m.predicted_iou = have_json ? iou.at(id) : 1.0;
    masks.push_back(std::move(m));
  }
  return masks;
}

std::vector<ScoreMask> ReadMasks(const std::string& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return ReadMaskFolder(path);
  if (fs::exists(path, ec)) return ReadInstanceMap(path);
  Fail(path, "mask path does not exist (expected a mask folder or an instance-id PNG)");
}

}  // namespace flowclas::eval
