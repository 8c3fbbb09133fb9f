#include "apps/image_inputs.h"

#include <algorithm>
#include <filesystem>
#include <sstream>
#include <stdexcept>

#include "data/dataset_spec.h"
#include "data/image_io.h"

namespace flowclas::apps {

namespace fs = std::filesystem;

namespace {
bool IsImageFile(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".webp" || ext == ".bmp";
}
}  // namespace

ImageInputs::ImageInputs(const std::string& spec) {
  if (spec.empty())
    throw std::invalid_argument("no images given (files, a folder or a dataset spec)");
  std::error_code ec;
  if (fs::is_directory(spec, ec)) {
    for (const auto& e : fs::directory_iterator(spec))
      if (e.is_regular_file() && IsImageFile(e.path())) files_.push_back(e.path().string());
    std::sort(files_.begin(), files_.end());
    if (files_.empty()) throw std::invalid_argument(spec + ": no image files in this folder");
  } else if (spec.find(':') != std::string::npos && !fs::exists(spec, ec)) {
    dataset_ = data::OpenDataset(spec);
    if (dataset_->size() == 0) throw std::invalid_argument(spec + ": the dataset has no images");
  } else {
    std::stringstream list(spec);
    for (std::string f; std::getline(list, f, ',');)
      if (!f.empty()) files_.push_back(f);
    for (const std::string& f : files_)
      if (!fs::is_regular_file(f, ec)) throw std::invalid_argument(f + ": no such image file");
  }
}

int64_t ImageInputs::size() const {
  return dataset_ ? dataset_->size() : static_cast<int64_t>(files_.size());
}

data::Sample ImageInputs::Get(int64_t i) const {
  if (dataset_) {
    data::Sample s = dataset_->Get(i);
    s.name = FileStem(s.name);
    return s;
  }
  data::Sample s;
  s.image = data::ReadImage(files_[i]);
  s.name = FileStem(files_[i]);
  return s;
}

std::string FileStem(const std::string& name) {
  std::string stem = fs::path(name).stem().string();
  for (char& c : stem)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_' && c != '.') c = '_';
  return stem.empty() ? "image" : stem;
}

}  // namespace flowclas::apps
