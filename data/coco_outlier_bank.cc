#include "data/coco_outlier_bank.h"

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>

#include "data/coco_mask.h"
#include "data/image_io.h"
#include "data/label_lut.h"

namespace flowclas::data {

namespace fs = std::filesystem;
using nlohmann::json;

std::vector<std::string> DefaultCocoExcludedClasses() {
  return {"person", "bicycle", "car", "motorcycle", "bus", "truck", "traffic light", "stop sign"};
}

CocoOutlierBank::CocoOutlierBank(const CocoOutlierOptions& options) : options_(options) {
  const std::string& path = options.annotation_file;
  auto fail = [&](const std::string& what) { throw std::runtime_error(path + ": " + what); };
  std::ifstream in(path);
  if (!in) fail("cannot open COCO annotation file");
  if (!fs::is_directory(options.image_dir))
    throw std::runtime_error(options.image_dir + ": COCO image folder is not a directory");
  json j;
  try {
    in >> j;
  } catch (const json::exception& e) {
    fail(std::string("malformed JSON: ") + e.what());
  }
  if (!j.is_object() || !j.contains("images") || !j.contains("annotations") ||
      !j.contains("categories") || !j["images"].is_array() || !j["annotations"].is_array())
    fail("not a COCO instances file (needs images, annotations and categories arrays)");

  try {
    std::map<std::string, int64_t> category_id;
    for (const json& c : j["categories"]) category_id[c.at("name").get<std::string>()] = c.at("id");
    std::set<int64_t> excluded;
    for (const std::string& name : options.excluded_classes) {
      auto it = category_id.find(name);
      if (it == category_id.end()) fail("excluded class \"" + name + "\" is not a category");
      excluded.insert(it->second);
    }

    std::map<int64_t, size_t> index_of;
    std::vector<Image> all;
    for (const json& im : j["images"]) {
      Image image;
      image.file = im.at("file_name").get<std::string>();
      image.height = im.at("height");
      image.width = im.at("width");
      if (image.height <= 0 || image.width <= 0) fail("image " + image.file + " has no size");
      index_of[im.at("id").get<int64_t>()] = all.size();
      all.push_back(std::move(image));
    }
    std::vector<bool> has_excluded(all.size(), false);
    for (const json& a : j["annotations"]) {
      const int64_t image_id = a.at("image_id");
      auto it = index_of.find(image_id);
      if (it == index_of.end())
        fail("annotation " + std::to_string(a.value("id", int64_t{-1})) +
             " refers to unknown image id " + std::to_string(image_id));
      Image& image = all[it->second];
      const std::string what = path + ": annotation " +
                               std::to_string(a.value("id", int64_t{-1})) + " of " + image.file;
      Instance inst;
      const json& seg = a.at("segmentation");
      if (seg.is_array()) {
        for (const json& poly : seg) inst.polygons.push_back(poly.get<std::vector<double>>());
        // Validates coordinates now, so a bad file fails when it is opened.
        (void)RasterizePolygons(inst.polygons, image.height, image.width, what);
      } else if (seg.is_object()) {
        const std::vector<int> size = seg.at("size").get<std::vector<int>>();
        if (size.size() != 2 || size[0] != image.height || size[1] != image.width)
          throw std::runtime_error(what + ": RLE size does not match the image's " +
                                   std::to_string(image.height) + "x" +
                                   std::to_string(image.width));
        inst.is_rle = true;
        inst.rle_counts = seg.at("counts").is_string()
                              ? ParseRleString(seg.at("counts").get<std::string>(), what)
                              : seg.at("counts").get<std::vector<int64_t>>();
        int64_t total = 0;
        for (int64_t c : inst.rle_counts) total += c;
        if (total != int64_t{image.height} * image.width)
          throw std::runtime_error(what + ": RLE does not cover the image exactly");
      } else {
        throw std::runtime_error(what + ": segmentation is neither polygons nor RLE");
      }
      const bool crowd = a.value("iscrowd", 0) != 0;
      const double area = a.value("area", 0.0);
      const bool is_excluded = excluded.count(a.at("category_id").get<int64_t>()) > 0;
      if (is_excluded) has_excluded[it->second] = true;
      inst.keep = !crowd && area >= options.min_instance_area && !is_excluded;
      image.instances.push_back(std::move(inst));
    }
    for (size_t i = 0; i < all.size(); ++i) {
      bool any = false;
      for (const Instance& inst : all[i].instances) any = any || inst.keep;
      const bool excluded_image =
          options.exclusion == CocoOutlierOptions::Exclusion::kImage && has_excluded[i];
      const bool small = std::min(all[i].height, all[i].width) < options.min_image_side;
      if (any && !excluded_image && !small)
        images_.push_back(std::move(all[i]));
      else
        ++dropped_images_;
    }
  } catch (const json::exception& e) {
    fail(std::string("unexpected COCO structure: ") + e.what());
  }
  if (images_.empty()) fail("no image is left after filtering (every image was dropped)");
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
    const cv::Mat m = inst.is_rle ? DecodeRle(inst.rle_counts, im.height, im.width, path)
                                  : RasterizePolygons(inst.polygons, im.height, im.width, path);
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
         " images (" + std::to_string(dropped_images_) + " dropped)";
}

}  // namespace flowclas::data
