#include "data/coco_outlier_bank.h"

#include <glog/logging.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>
#include <unordered_map>

#include "data/coco_mask.h"
#include "data/image_io.h"
#include "data/label_lut.h"

namespace flowclas::data {

namespace fs = std::filesystem;
using nlohmann::json;

std::vector<std::string> DefaultCocoExcludedClasses() {
  return {"person", "bicycle", "car", "motorcycle", "bus", "truck", "traffic light", "stop sign"};
}

std::vector<std::vector<double>> CocoOutlierBank::Instance::Polygons() const {
  std::vector<std::vector<double>> out;
  uint32_t begin = 0;
  for (uint32_t end : polygon_ends) {
    out.emplace_back(coords.begin() + begin, coords.begin() + end);
    begin = end;
  }
  return out;
}

namespace {

// Thrown for one bad annotation: skipped and counted, or an error under strict_annotations.
struct BadAnnotation {
  std::string why;
};

// An annotation as read, before its image (and the categories, which come last in COCO's own
// files) are known.
struct Pending {
  int64_t id = -1;
  int64_t image_id = 0;
  bool has_shape = false;  // false: the annotation is bad (why), only its class is still used
  std::string why;
  int rle_height = 0, rle_width = 0;
  CocoOutlierBank::Instance inst;
};

int64_t IntField(const json& a, const char* key) {
  auto it = a.find(key);
  if (it == a.end() || !it->is_number_integer())
    throw BadAnnotation{std::string("no integer \"") + key + "\""};
  return it->get<int64_t>();
}

// Reads the shape; throws BadAnnotation for anything that is not a polygon list or an RLE.
void ReadShape(const json& seg, Pending& p) {
  CocoOutlierBank::Instance& inst = p.inst;
  if (seg.is_array()) {
    if (seg.empty()) throw BadAnnotation{"empty polygon list"};
    for (const json& poly : seg) {
      if (!poly.is_array()) throw BadAnnotation{"a polygon is not a list of numbers"};
      if (poly.size() < 6 || poly.size() % 2 != 0)
        throw BadAnnotation{"polygon with " + std::to_string(poly.size()) +
                            " coordinates (needs an even number >= 6)"};
      for (const json& v : poly) {
        if (!v.is_number()) throw BadAnnotation{"a polygon coordinate is not a number"};
        const double x = v.get<double>();
        if (!std::isfinite(x) || std::abs(x) > 1e7)
          throw BadAnnotation{"polygon coordinate " + std::to_string(x)};
        inst.coords.push_back(static_cast<float>(x));
      }
      inst.polygon_ends.push_back(static_cast<uint32_t>(inst.coords.size()));
    }
    return;
  }
  if (!seg.is_object()) throw BadAnnotation{"segmentation is neither polygons nor RLE"};
  auto size = seg.find("size");
  auto counts = seg.find("counts");
  if (size == seg.end() || !size->is_array() || size->size() != 2 ||
      !(*size)[0].is_number_integer() || !(*size)[1].is_number_integer())
    throw BadAnnotation{"RLE without a [height, width] size"};
  const int64_t h = (*size)[0].get<int64_t>(), w = (*size)[1].get<int64_t>();
  if (h <= 0 || w <= 0 || h > std::numeric_limits<int>::max() ||
      w > std::numeric_limits<int>::max())
    throw BadAnnotation{"RLE size is not positive"};
  p.rle_height = static_cast<int>(h);
  p.rle_width = static_cast<int>(w);
  if (counts == seg.end()) throw BadAnnotation{"RLE without counts"};
  inst.is_rle = true;
  auto push = [&](int64_t c) {
    if (c < 0 || c > std::numeric_limits<uint32_t>::max())
      throw BadAnnotation{"RLE run " + std::to_string(c) + " is negative or too long"};
    inst.rle_counts.push_back(static_cast<uint32_t>(c));
  };
  if (counts->is_string()) {
    std::vector<int64_t> parsed;
    try {
      parsed = ParseRleString(counts->get_ref<const std::string&>(), "RLE");
    } catch (const std::runtime_error& e) {
      throw BadAnnotation{e.what()};
    }
    for (int64_t c : parsed) push(c);
  } else if (counts->is_array()) {
    for (const json& c : *counts) {
      if (!c.is_number_integer()) throw BadAnnotation{"an RLE count is not an integer"};
      if (c.is_number_unsigned() && c.get<uint64_t>() > std::numeric_limits<uint32_t>::max())
        throw BadAnnotation{"RLE run is too long"};
      push(c.get<int64_t>());
    }
  } else {
    throw BadAnnotation{"RLE counts are neither a string nor a list"};
  }
}

// Checks the shape against its image; clips polygon points up to 1 px outside onto the border.
void FitToImage(Pending& p, const CocoOutlierBank::Image& image) {
  CocoOutlierBank::Instance& inst = p.inst;
  if (inst.is_rle) {
    if (p.rle_height != image.height || p.rle_width != image.width)
      throw BadAnnotation{"RLE size " + std::to_string(p.rle_height) + "x" +
                          std::to_string(p.rle_width) + " does not match the image's " +
                          std::to_string(image.height) + "x" + std::to_string(image.width)};
    const uint64_t n = uint64_t(image.height) * uint64_t(image.width);
    uint64_t total = 0;
    for (uint32_t c : inst.rle_counts) total += c;  // <= 2^32 runs of < 2^32: no overflow
    if (total != n)
      throw BadAnnotation{"RLE runs cover " + std::to_string(total) + " pixels, the image has " +
                          std::to_string(n)};
    return;
  }
  constexpr float kTolerance = 1.0f;
  const float limit[2] = {static_cast<float>(image.width), static_cast<float>(image.height)};
  for (size_t i = 0; i < inst.coords.size(); ++i) {
    float& v = inst.coords[i];
    const float hi = limit[i % 2];
    if (v < -kTolerance || v > hi + kTolerance)
      throw BadAnnotation{"polygon point " + std::string(i % 2 ? "y = " : "x = ") +
                          std::to_string(v) + " lies outside the " +
                          std::to_string(image.width) + "x" + std::to_string(image.height) +
                          " image"};
    v = std::clamp(v, 0.0f, hi);
  }
}

using Image = CocoOutlierBank::Image;

// One read of an instances file. The stream parse hands each image, annotation and category over
// as it completes; an annotation whose image has not come yet waits until the end (COCO's files
// list images first, but JSON does not promise it). A bad annotation is skipped and counted, or
// fails the read under strict_annotations; its class still counts against its image.
class InstancesReader {
 public:
  explicit InstancesReader(const CocoOutlierOptions& options) : options_(options) {}

  // Reads the whole stream; throws for anything that is not a COCO instances file.
  void Parse(std::istream& in);
  // The category ids of the excluded class names; throws naming one that is not a category.
  std::set<int64_t> ExcludedCategories() const;
  // Attaches the annotations that came before their image (or skips them: unknown image id).
  void ResolvePending();
  // Per image: whether a skipped annotation of an `excluded` class belongs to it.
  std::vector<bool> SkippedExcluded(const std::set<int64_t>& excluded) const;

  std::vector<Image>& images() { return all_; }
  int64_t skipped() const { return skipped_; }
  // "<file>: skipped N bad annotations (ids a, b, ...; first: <why>)".
  std::string SkippedSummary() const;
  [[noreturn]] void Fail(const std::string& what) const {
    throw std::runtime_error(options_.annotation_file + ": " + what);
  }

 private:
  void Skip(const Pending& p, const std::string& why);
  void Resolve(Pending& p, size_t image_index);
  void OnImage(const json& im);
  void OnAnnotation(const json& a);
  void OnCategory(const json& c);

  const CocoOutlierOptions& options_;
  std::vector<Image> all_;
  std::unordered_map<int64_t, size_t> index_of_;
  std::map<std::string, int64_t> category_id_;
  std::vector<Pending> pending_;  // annotations whose image was not known yet
  // (image index, category) of the bad annotations: their class still excludes their image.
  std::vector<std::pair<size_t, int64_t>> bad_classes_;
  int64_t skipped_ = 0;
  std::vector<int64_t> skipped_ids_;  // the first few
  std::string first_reason_;
};

void InstancesReader::Skip(const Pending& p, const std::string& why) {
  const std::string what = "annotation " + std::to_string(p.id) + ": " + why;
  if (options_.strict_annotations) Fail(what + " (strict annotations)");
  if (skipped_ == 0) first_reason_ = what;
  if (skipped_ids_.size() < 5) skipped_ids_.push_back(p.id);
  ++skipped_;
}

// Fits an annotation whose image is known; a bad one keeps only its class (has_shape false).
void InstancesReader::Resolve(Pending& p, size_t image_index) {
  if (p.has_shape) {
    try {
      FitToImage(p, all_[image_index]);
    } catch (const BadAnnotation& b) {
      p.has_shape = false;
      p.why = b.why;
    }
  }
  if (!p.has_shape) {
    Skip(p, p.why);
    bad_classes_.emplace_back(image_index, p.inst.category_id);
    return;
  }
  all_[image_index].instances.push_back(std::move(p.inst));
}

void InstancesReader::OnImage(const json& im) {
  auto field = [&](const char* key) -> const json& {
    auto it = im.find(key);
    if (it == im.end()) Fail(std::string("an image entry has no \"") + key + "\"");
    return *it;
  };
  const json& id = field("id");
  const json& file = field("file_name");
  const json& h = field("height");
  const json& w = field("width");
  if (!id.is_number_integer() || !file.is_string() || !h.is_number_integer() ||
      !w.is_number_integer())
    Fail("an image entry has a mistyped id, file_name, height or width");
  Image image;
  image.file = file.get<std::string>();
  const int64_t height = h.get<int64_t>(), width = w.get<int64_t>();
  if (height <= 0 || width <= 0) Fail("image " + image.file + " has no size");
  if (height > MaxImagePixels() / width)
    Fail("image " + image.file + " declares " + std::to_string(width) + "x" +
         std::to_string(height) + " pixels, more than the limit of " +
         std::to_string(MaxImagePixels()));
  image.height = static_cast<int>(height);
  image.width = static_cast<int>(width);
  if (!index_of_.emplace(id.get<int64_t>(), all_.size()).second)
    Fail("image id " + std::to_string(id.get<int64_t>()) + " appears twice");
  all_.push_back(std::move(image));
}

void InstancesReader::OnAnnotation(const json& a) {
  Pending p;
  try {
    if (!a.is_object()) throw BadAnnotation{"not a JSON object"};
    auto id = a.find("id");
    if (id != a.end() && id->is_number_integer()) p.id = id->get<int64_t>();
    p.image_id = IntField(a, "image_id");
    p.inst.category_id = IntField(a, "category_id");
    auto crowd = a.find("iscrowd");
    p.inst.crowd = crowd != a.end() && crowd->is_number() && crowd->get<double>() != 0;
    auto area = a.find("area");
    // Clamped before the cast: a double beyond float's range cast to float is undefined.
    const double area_value = area != a.end() && area->is_number() ? area->get<double>() : 0.0;
    p.inst.area = static_cast<float>(std::clamp(area_value, -1e30, 1e30));
  } catch (const BadAnnotation& b) {
    Skip(p, b.why);  // without image and class there is nothing left to use
    return;
  }
  try {
    auto seg = a.find("segmentation");
    if (seg == a.end()) throw BadAnnotation{"no segmentation"};
    ReadShape(*seg, p);
    p.has_shape = true;
  } catch (const BadAnnotation& b) {
    p.why = b.why;
  }
  auto it = index_of_.find(p.image_id);
  if (it != index_of_.end())
    Resolve(p, it->second);
  else
    pending_.push_back(std::move(p));
}

void InstancesReader::OnCategory(const json& c) {
  auto name = c.find("name");
  auto id = c.find("id");
  if (name == c.end() || !name->is_string() || id == c.end() || !id->is_number_integer())
    Fail("a category entry needs a string name and an integer id");
  category_id_[name->get<std::string>()] = id->get<int64_t>();
}

// Stream parse: each element of the three arrays is handed over when complete and then
// discarded, so the document is never held whole (a DOM of train2017 costs several GB).
void InstancesReader::Parse(std::istream& in) {
  enum class Section { kOther, kImages, kAnnotations, kCategories };
  Section section = Section::kOther;
  bool section_is_array = false;
  bool seen[3] = {false, false, false};
  auto callback = [&](int depth, json::parse_event_t event, json& parsed) -> bool {
    using E = json::parse_event_t;
    if (depth == 0 && event == E::object_start) return true;
    if (depth == 0 && (event == E::array_start || event == E::value))
      Fail("not a COCO instances file (the top level is not a JSON object)");
    if (depth == 1) {
      if (event == E::key) {
        const std::string& k = parsed.get_ref<const std::string&>();
        section = k == "images"        ? Section::kImages
                  : k == "annotations" ? Section::kAnnotations
                  : k == "categories"  ? Section::kCategories
                                       : Section::kOther;
        section_is_array = false;
        return true;
      }
      if (event == E::array_start) {
        section_is_array = true;
        if (section != Section::kOther) seen[static_cast<int>(section) - 1] = true;
        return true;
      }
      if (section != Section::kOther && (event == E::object_start || event == E::value))
        Fail("not a COCO instances file (images, annotations and categories must be arrays)");
      // Other top-level fields (info, licenses) are dropped as soon as they are complete.
      return event == E::object_start;
    }
    if (depth == 2 && section_is_array && section != Section::kOther) {
      if (event == E::object_end) {
        if (section == Section::kImages)
          OnImage(parsed);
        else if (section == Section::kAnnotations)
          OnAnnotation(parsed);
        else
          OnCategory(parsed);
        return false;
      }
      if (event == E::value || event == E::array_end) {
        if (section == Section::kAnnotations) {
          OnAnnotation(parsed);
          return false;
        }
        Fail(std::string("not a COCO instances file (an entry of ") +
             (section == Section::kImages ? "images" : "categories") + " is not an object)");
      }
    }
    return true;
  };
  try {
    const json rest = json::parse(in, callback);  // what is left: the emptied arrays
    (void)rest;
  } catch (const json::exception& e) {
    Fail(std::string("malformed JSON: ") + e.what());
  }
  if (!seen[0] || !seen[1] || !seen[2])
    Fail("not a COCO instances file (needs images, annotations and categories arrays)");
}

std::set<int64_t> InstancesReader::ExcludedCategories() const {
  std::set<int64_t> excluded;
  for (const std::string& name : options_.excluded_classes) {
    auto it = category_id_.find(name);
    if (it == category_id_.end()) Fail("excluded class \"" + name + "\" is not a category");
    excluded.insert(it->second);
  }
  return excluded;
}

void InstancesReader::ResolvePending() {
  for (Pending& p : pending_) {
    auto it = index_of_.find(p.image_id);
    if (it == index_of_.end()) {
      Skip(p, "refers to unknown image id " + std::to_string(p.image_id));
      continue;
    }
    Resolve(p, it->second);
  }
  pending_.clear();
  pending_.shrink_to_fit();
}

std::vector<bool> InstancesReader::SkippedExcluded(const std::set<int64_t>& excluded) const {
  std::vector<bool> has_excluded(all_.size(), false);
  for (const auto& [i, category] : bad_classes_)
    if (excluded.count(category)) has_excluded[i] = true;
  return has_excluded;
}

std::string InstancesReader::SkippedSummary() const {
  std::vector<int64_t> ids_shown = skipped_ids_;
  std::sort(ids_shown.begin(), ids_shown.end());
  std::string ids;
  for (int64_t id : ids_shown) ids += (ids.empty() ? "" : ", ") + std::to_string(id);
  if (skipped_ > static_cast<int64_t>(ids_shown.size())) ids += ", ...";
  return options_.annotation_file + ": skipped " + std::to_string(skipped_) + " bad annotation" +
         (skipped_ == 1 ? "" : "s") + " (ids " + ids + "; first: " + first_reason_ + ")";
}

}  // namespace

CocoOutlierBank::CocoOutlierBank(const CocoOutlierOptions& options) : options_(options) {
  std::ifstream in(options.annotation_file, std::ios::binary);
  if (!in) throw std::runtime_error(options.annotation_file + ": cannot open COCO annotation file");
  Load(in);
}

CocoOutlierBank::CocoOutlierBank(const CocoOutlierOptions& options, std::istream& annotations)
    : options_(options) {
  Load(annotations);
}

// Reads the file, then keeps each image with an instance left to paste: instances of excluded
// classes, crowds and small ones are not kept, and an image showing an excluded class (under
// Exclusion::kImage) or smaller than min_image_side is dropped.
void CocoOutlierBank::Load(std::istream& in) {
  if (!fs::is_directory(options_.image_dir))
    throw std::runtime_error(options_.image_dir + ": COCO image folder is not a directory");
  InstancesReader reader(options_);
  reader.Parse(in);
  const std::set<int64_t> excluded = reader.ExcludedCategories();
  reader.ResolvePending();

  std::vector<Image>& all = reader.images();
  std::vector<bool> has_excluded = reader.SkippedExcluded(excluded);
  for (size_t i = 0; i < all.size(); ++i) {
    bool any = false;
    for (Instance& inst : all[i].instances) {
      const bool is_excluded = excluded.count(inst.category_id) > 0;
      if (is_excluded) has_excluded[i] = true;
      inst.keep = !inst.crowd && inst.area >= options_.min_instance_area && !is_excluded;
      any = any || inst.keep;
    }
    const bool excluded_image =
        options_.exclusion == CocoOutlierOptions::Exclusion::kImage && has_excluded[i];
    const bool small = std::min(all[i].height, all[i].width) < options_.min_image_side;
    if (any && !excluded_image && !small)
      images_.push_back(std::move(all[i]));
    else
      ++dropped_images_;
  }
  skipped_annotations_ = reader.skipped();
  if (skipped_annotations_ > 0) {
    skipped_summary_ = reader.SkippedSummary();
    LOG(WARNING) << skipped_summary_;
  }
  if (images_.empty()) reader.Fail("no image is left after filtering (every image was dropped)");
}

OutlierSample CocoOutlierBank::Get(int64_t index) const {
  if (index < 0 || index >= size())
    throw std::out_of_range("coco outlier bank: index " + std::to_string(index));
  const Image& im = images_[index];
  const std::string path = (fs::path(options_.image_dir) / im.file).string();
  OutlierSample s;
  s.image = ReadImage(path);
  if (s.image.rows != im.height || s.image.cols != im.width)
    throw std::runtime_error(path + ": image is " + std::to_string(s.image.cols) + "x" +
                             std::to_string(s.image.rows) + " but the annotations say " +
                             std::to_string(im.width) + "x" + std::to_string(im.height));
  s.mask = cv::Mat::zeros(im.height, im.width, CV_8UC1);
  cv::Mat ignored = cv::Mat::zeros(im.height, im.width, CV_8UC1);
  for (const Instance& inst : im.instances) {
    const cv::Mat m =
        inst.is_rle ? DecodeRle(std::vector<int64_t>(inst.rle_counts.begin(), inst.rle_counts.end()),
                                im.height, im.width, path)
                    : RasterizePolygons(inst.Polygons(), im.height, im.width, path);
    (inst.keep ? s.mask : ignored).setTo(1, m);
  }
  // Objects win over ignored regions where they overlap (a kept instance is never hidden).
  cv::Mat object = s.mask.clone();
  s.mask.setTo(kVoidLabel, ignored);
  s.mask.setTo(kOutlierLabel, object);
  s.name = im.file;
  return s;
}

std::string CocoOutlierBank::Describe() const {
  return "coco outliers " + options_.annotation_file + ": " + std::to_string(images_.size()) +
         " images (" + std::to_string(dropped_images_) + " dropped" +
         (skipped_annotations_ > 0
              ? ", " + std::to_string(skipped_annotations_) + " bad annotations skipped"
              : std::string()) +
         ")";
}

}  // namespace flowclas::data
