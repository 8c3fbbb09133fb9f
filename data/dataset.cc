#include "data/dataset.h"

#include <algorithm>
#include <filesystem>
#include <stdexcept>

#include "data/image_io.h"

namespace flowclas::data {

namespace fs = std::filesystem;

FileListDataset::FileListDataset(std::vector<FileEntry> entries, LabelLut lut, LabelKind kind,
                                 int num_classes, std::string description)
    : entries_(std::move(entries)),
      lut_(lut),
      kind_(kind),
      num_classes_(num_classes),
      description_(std::move(description)) {
  if (entries_.empty()) throw std::runtime_error(description_ + ": no images found");
}

Sample FileListDataset::Get(int64_t index) const {
  if (index < 0 || index >= size())
    throw std::out_of_range(description_ + ": index " + std::to_string(index) + " of " +
                            std::to_string(size()));
  const FileEntry& e = entries_[index];
  Sample s;
  s.image = ReadImage(e.image_path);
  s.labels = ReadLabel(e.label_path);
  CheckSameSize(s.image, s.labels, e.label_path);
  lut_.Apply(&s.labels, e.label_path);
  s.name = e.name;
  return s;
}

std::string FileListDataset::Describe() const {
  return description_ + ": " + std::to_string(entries_.size()) + " images";
}

void RequireDirectory(const std::string& path, const std::string& what, const std::string& hint) {
  std::error_code ec;
  if (!fs::is_directory(path, ec))
    throw std::runtime_error(what + ": " + path + " is not a directory (" + hint + ")");
}

std::vector<std::string> ListFiles(const std::string& dir, const std::string& suffix) {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (!e.is_regular_file()) continue;
    const std::string name = e.path().filename().string();
    if (name.size() >= suffix.size() &&
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
      out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace flowclas::data
