#include "tests/test_data.h"

#include <cstdlib>
#include <filesystem>

namespace flowclas::testing {

namespace fs = std::filesystem;

std::string SharedDataDir(const std::string& sub) {
  const char* env = std::getenv("FLOWCLAS_SHARED_DIR");
  const fs::path root = (env && *env) ? fs::path(env) : fs::path("../shared");
  const fs::path dir = root / "data" / sub;
  std::error_code ec;
  return fs::is_directory(dir, ec) ? dir.string() : std::string();
}

std::string FixtureDir() { return std::string(FLOWCLAS_SOURCE_DIR) + "/tests/reference/fixtures"; }

}  // namespace flowclas::testing
