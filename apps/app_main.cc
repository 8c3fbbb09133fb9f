#include "apps/app_main.h"

#include <gflags/gflags.h>
#include <malloc.h>

#include <cstdio>
#include <exception>
#include <stdexcept>

#include "data/image_io.h"

// Shared by every flowclas_* binary: decoders refuse images whose header declares more pixels.
DEFINE_int64(max_image_megapixels, flowclas::data::kDefaultMaxImagePixels / 1'000'000,
             "refuse images and label maps whose header declares more than this many megapixels "
             "(checked before anything is allocated; raise it for panoramas or aerial tiles)");

namespace flowclas::apps {

int AppMain(int argc, char** argv, const char* name, const char* usage,
            const std::function<int()>& run) {
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  gflags::SetUsageMessage(usage);
  gflags::ParseCommandLineFlags(&argc, &argv, true);
  try {
    if (FLAGS_max_image_megapixels <= 0)
      throw std::invalid_argument("--max_image_megapixels must be positive");
    data::SetMaxImagePixels(FLAGS_max_image_megapixels * 1'000'000);
    return run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", name, e.what());
    return 1;
  }
}

}  // namespace flowclas::apps
