#include "apps/app_main.h"

#include <gflags/gflags.h>
#include <malloc.h>

#include <cstdio>
#include <exception>

namespace flowclas::apps {

int AppMain(int argc, char** argv, const char* name, const char* usage,
            const std::function<int()>& run) {
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  gflags::SetUsageMessage(usage);
  gflags::ParseCommandLineFlags(&argc, &argv, true);
  try {
    return run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", name, e.what());
    return 1;
  }
}

}  // namespace flowclas::apps
