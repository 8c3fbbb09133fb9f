// Writes contact sheets of mixed training images and their colourised labels, for people to
// look at: contact_sheet_synthetic.png (always) and contact_sheet_cityscapes_coco.png (when the
// real data is present), in the test's working directory (the build tree).

#include <gtest/gtest.h>

#include <filesystem>
#include <iostream>

#include "data/cityscapes.h"
#include "data/coco_outlier_bank.h"
#include "data/copy_paste_mixer.h"
#include "data/image_io.h"
#include "data/label_colors.h"
#include "data/label_lut.h"
#include "data/rng.h"
#include "data/synthetic_dataset.h"
#include "tests/test_data.h"

namespace flowclas::data {
namespace {

// One row per sample: I_mix, y_mix, x_out, y_out.
std::vector<std::vector<cv::Mat>> Rows(const Dataset& in, const OutlierBank& out,
                                       const CopyPasteOptions& opt, int n, uint64_t seed,
                                       std::vector<MixResult>* results) {
  CopyPasteMixer mixer(opt);
  std::vector<std::vector<cv::Mat>> rows;
  for (int k = 0; k < n; ++k) {
    std::mt19937_64 rng(SampleSeed(seed, k));
    const int64_t o = UniformInt(rng, 0, out.size() - 1);
    MixResult r = mixer.Mix(in.Get(k % in.size()), out.Get(o), rng);
    rows.push_back({r.mix_image, ColorizeSemantic(r.mix_labels), r.out_image,
                    ColorizeAnomaly(r.out_labels)});  // 0 gray, 254 cyan, 255 black
    results->push_back(std::move(r));
  }
  return rows;
}

// Every label tile of the sheet shows exactly the label colours (tiles are not rescaled when
// tile_width equals the crop width).
void ExpectTilesMatchLabels(const cv::Mat& sheet, const std::vector<MixResult>& results, int w) {
  constexpr int kGutter = 4;
  int y = kGutter;
  for (const MixResult& r : results) {
    const cv::Mat tile = sheet(cv::Rect(kGutter + (w + kGutter), y, w, r.mix_labels.rows));
    int bad = 0;
    for (int yy = 0; yy < tile.rows; ++yy)
      for (int xx = 0; xx < tile.cols; ++xx)
        bad += tile.at<cv::Vec3b>(yy, xx) != SemanticColor(r.mix_labels.at<uint8_t>(yy, xx));
    EXPECT_EQ(bad, 0);
    y += r.mix_labels.rows + kGutter;
  }
}

TEST(ContactSheet, SyntheticMixes) {
  SyntheticDatasetOptions d;
  d.size = 4;
  SyntheticDataset scenes(d);
  SyntheticOutlierBank bank({});
  CopyPasteOptions opt;
  opt.height = 256;
  opt.width = 512;
  std::vector<MixResult> results;
  const auto rows = Rows(scenes, bank, opt, 4, 1, &results);
  const cv::Mat sheet = MakeContactSheet(rows, 512);
  ExpectTilesMatchLabels(sheet, results, 512);
  const std::string path = std::filesystem::absolute("contact_sheet_synthetic.png").string();
  WritePng(path, sheet);
  std::cout << "wrote " << path << "\n";
  EXPECT_TRUE(std::filesystem::exists(path));
}

TEST(ContactSheet, CityscapesWithCocoObjects) {
  REQUIRE_SHARED_DATA(cs, "cityscapes");
  REQUIRE_SHARED_DATA(coco, "coco_tiny");
  auto scenes = OpenCityscapes(cs);
  CocoOutlierOptions c;
  c.annotation_file = coco + "/annotations/instances_val2017.json";
  c.image_dir = coco + "/val2017";
  CocoOutlierBank bank(c);
  CopyPasteOptions opt;  // official 512 x 1024 crops and factors
  std::vector<MixResult> results;
  const auto rows = Rows(*scenes, bank, opt, 3, 2, &results);
  const cv::Mat sheet = MakeContactSheet(rows, 512);  // tiles halved for the picture
  const std::string path = std::filesystem::absolute("contact_sheet_cityscapes_coco.png").string();
  WritePng(path, sheet);
  std::cout << "wrote " << path << "\n";
  for (const MixResult& r : results) EXPECT_GE(r.trace.object_box.area(), 0);
}

}  // namespace
}  // namespace flowclas::data
