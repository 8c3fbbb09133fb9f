// Loads a COCO instances file with the outlier bank's defaults and prints the kept images, the
// skipped-annotation summary, the wall time and the peak RSS:
//   python3 scripts/make_coco_scale.py /tmp/coco/instances_train2017.json
//   ./build/bench/coco_scale_load /tmp/coco/instances_train2017.json [IMAGE_DIR]
// IMAGE_DIR only has to exist (no image is read); it defaults to the file's folder.

#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>

#include "data/coco_outlier_bank.h"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s INSTANCES.json [IMAGE_DIR]\n", argv[0]);
    return 2;
  }
  flowclas::data::CocoOutlierOptions o;
  o.annotation_file = argv[1];
  o.image_dir = argc > 2 ? argv[2] : std::filesystem::path(argv[1]).parent_path().string();
  if (o.image_dir.empty()) o.image_dir = ".";
  const auto t0 = std::chrono::steady_clock::now();
  try {
    flowclas::data::CocoOutlierBank bank(o);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    std::printf("%s\nload %.2f s, peak RSS %.0f MB\n", bank.Describe().c_str(), s,
                u.ru_maxrss / 1024.0);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
