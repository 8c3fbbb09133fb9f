// The dependency rule of ../shared/docs/architecture.md and docs/design-notes.md, enforced on every
// `#include` of the tree:
//
//   graph/    nothing of ours
//   layers/   graph/                 losses/  graph/            optim/  graph/
//   model_io/ graph/ layers/
//   encoders/ graph/ (+ OpenCV DNN)
//   data/     graph/ encoders/ (+ OpenCV)
//   eval/     graph/'s thread helpers, atomic file writer and name tables; data/'s image decoding
//   dist/     nothing of ours (MPI)
//   train/    graph/ layers/ model_io/ encoders/ losses/ optim/ data/ eval/ dist/
//   deploy/   graph/ layers/ model_io/ encoders/ (+ include/flowclas/, the public headers, which
//   use
//             nothing of ours: only the standard library and OpenCV's core)
//   export/   graph/ layers/ (+ ONNX's protobuf schema)
//   examples/ nothing of ours but the installed <flowclas/...> headers
//   apps/     everything;  nothing outside apps/ includes apps/ (tests and benchmarks use train/)
//   gflags    in apps/ and bench/ only
//
// kRule below is that table, the one place the test reads it from. It is enforced twice: on the
// `#include`s of every source, and on the link edges of every library's CMakeLists.txt (a
// flowclas_<folder> library may link only the libraries of the folders it may include, and
// gflags only where the rule allows it), so that what is installed (the scoring libraries graph,
// layers, model_io, encoders, deploy) cannot pull training or MPI in through CMake either. The
// test walks the source tree, so a new file is checked the moment it exists; the other tests
// show that a forbidden edge of either kind is caught, on a small tree of their own.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include "tests/temp_path.h"

namespace flowclas {
namespace {

namespace fs = std::filesystem;

struct FolderRule {
  std::set<std::string> folders;  // whole folders of ours it may include
  std::set<std::string> headers;  // single headers beyond those ("graph/parallel.h")
  bool gflags = false;
};

const std::map<std::string, FolderRule> kRule = {
    {"graph", {{"graph"}, {}}},
    {"layers", {{"graph", "layers"}, {}}},
    {"losses", {{"graph", "losses"}, {}}},
    {"optim", {{"graph", "optim"}, {}}},
    {"model_io", {{"graph", "layers", "model_io"}, {}}},
    {"encoders", {{"graph", "encoders"}, {}}},
    {"data", {{"graph", "encoders", "data"}, {}}},
    // eval/ works on score maps and labels: graph/'s thread helpers, its atomic file writer and
    // its name tables (benchmark_run.h's metrics mode is chosen by name), and
    // data/'s image decoding (masks read from files); frames come from its callers.
    {"eval",
     {{"eval"},
      {"graph/parallel.h", "graph/atomic_file.h", "graph/enum_names.h", "data/image_io.h"}}},
    {"dist", {{"dist"}, {}}},
    {"train",
     {{"graph", "layers", "model_io", "encoders", "losses", "optim", "data", "eval", "dist",
       "train"},
      {}}},
    {"deploy", {{"graph", "layers", "model_io", "encoders", "deploy"}, {}}},
    {"export", {{"graph", "layers", "export"}, {}}},
    {"include", {{}, {}}},
    {"examples", {{}, {}}},
    {"apps",
     {{"graph", "layers", "model_io", "encoders", "losses", "optim", "data", "eval", "dist",
       "train", "deploy", "export", "apps"},
      {},
      true}},
    {"tests",
     {{"graph", "layers", "model_io", "encoders", "losses", "optim", "data", "eval", "dist",
       "train", "deploy", "export", "tests"},
      {}}},
    {"bench",
     {{"graph", "layers", "model_io", "encoders", "losses", "optim", "data", "eval", "dist",
       "train", "deploy", "export", "bench"},
      {},
      true}},
};

// "file:line: what" for every include of `root`'s sources that the rule forbids.
std::vector<std::string> Violations(const fs::path& root) {
  static const std::regex ours(R"(^\s*#\s*include\s+"([a-z_]+)/([^"]+)\")");
  static const std::regex gflags(R"(^\s*#\s*include\s+<gflags/)");
  std::vector<std::string> out;
  for (const auto& [folder, rule] : kRule) {
    if (!fs::is_directory(root / folder)) continue;
    for (const auto& entry : fs::recursive_directory_iterator(root / folder)) {
      const std::string ext = entry.path().extension().string();
      if (!entry.is_regular_file() || (ext != ".h" && ext != ".cc")) continue;
      std::ifstream in(entry.path());
      int line_no = 0;
      for (std::string line; std::getline(in, line);) {
        ++line_no;
        const std::string where =
            fs::relative(entry.path(), root).string() + ":" + std::to_string(line_no) + ": ";
        std::smatch m;
        if (std::regex_search(line, m, ours)) {
          const std::string target = m[1].str() + "/" + m[2].str();
          if (!kRule.count(m[1].str())) continue;  // not one of our folders
          if (!rule.folders.count(m[1].str()) && !rule.headers.count(target))
            out.push_back(where + folder + "/ may not include \"" + target + "\"");
        } else if (std::regex_search(line, gflags) && !rule.gflags) {
          out.push_back(where + "gflags belongs in apps/ and bench/ only");
        }
      }
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

// "folder/CMakeLists.txt: what" for every link edge of a flowclas_<folder> library that the rule
// forbids: the DEPS of add_project_library(flowclas_<folder> ...) and every
// target_link_libraries(flowclas_<folder> ...) in that folder's CMakeLists.txt.
std::vector<std::string> LinkViolations(const fs::path& root) {
  static const std::regex call(
      R"((add_project_library|target_link_libraries)\s*\(\s*flowclas_(\w+)([^)]*)\))");
  static const std::regex ours(R"(\bflowclas_(\w+))");
  static const std::regex gflags(R"(\bgflags\b)");
  std::vector<std::string> out;
  for (const auto& [folder, rule] : kRule) {
    const fs::path cmake = root / folder / "CMakeLists.txt";
    if (!fs::is_regular_file(cmake)) continue;
    std::ifstream in(cmake);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    text = std::regex_replace(text, std::regex("#[^\n]*"), "");  // comments name libraries too
    const std::string where = folder + "/CMakeLists.txt: ";
    for (std::sregex_iterator m(text.begin(), text.end(), call), end; m != end; ++m) {
      if ((*m)[2].str() != folder) continue;  // another target of the folder (a bench, a test)
      const std::string deps = (*m)[3].str();
      for (std::sregex_iterator d(deps.begin(), deps.end(), ours); d != end; ++d) {
        const std::string target = (*d)[1].str();
        if (!kRule.count(target)) continue;  // a source list variable, not one of our libraries
        bool allowed = rule.folders.count(target) > 0;
        for (const std::string& header : rule.headers)
          allowed = allowed || header.rfind(target + "/", 0) == 0;
        if (!allowed)
          out.push_back(where + "flowclas_" + folder + " may not link flowclas_" + target);
      }
      if (std::regex_search(deps, gflags) && !rule.gflags)
        out.push_back(where + "flowclas_" + folder + " may not link gflags");
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

TEST(DependencyRule, NoIncludeCrossesTheRule) {
  const std::vector<std::string> violations = Violations(FLOWCLAS_SOURCE_DIR);
  std::string list;
  for (const std::string& v : violations) list += "  " + v + "\n";
  EXPECT_TRUE(violations.empty()) << "forbidden includes:\n" << list;
}

TEST(DependencyRule, NoLinkEdgeCrossesTheRule) {
  const std::vector<std::string> violations = LinkViolations(FLOWCLAS_SOURCE_DIR);
  std::string list;
  for (const std::string& v : violations) list += "  " + v + "\n";
  EXPECT_TRUE(violations.empty()) << "forbidden link edges:\n" << list;
}

TEST(DependencyRule, AForbiddenLinkEdgeIsCaught) {
  const fs::path root = ::flowclas::testing::UniqueTempPath("dependency_rule_links");
  fs::remove_all(root);
  for (const char* d : {"deploy", "layers", "eval"}) fs::create_directories(root / d);
  std::ofstream(root / "deploy/CMakeLists.txt")
      << "# flowclas_train is named in a comment only\n"
         "add_project_library(flowclas_deploy SOURCES ${SRC} DEPS flowclas_model_io\n"
         "                    flowclas_train)\n";
  std::ofstream(root / "layers/CMakeLists.txt")
      << "add_project_library(flowclas_layers SOURCES a.cc DEPS flowclas_graph)\n"
         "target_link_libraries(flowclas_layers PRIVATE gflags)\n"
         "target_link_libraries(layers_bench PRIVATE flowclas_train)\n";
  std::ofstream(root / "eval/CMakeLists.txt")  // data/ through the one header eval may include
      << "add_project_library(flowclas_eval SOURCES ${S} DEPS flowclas_graph flowclas_data)\n";
  EXPECT_EQ(LinkViolations(root),
            (std::vector<std::string>{
                "deploy/CMakeLists.txt: flowclas_deploy may not link flowclas_train",
                "layers/CMakeLists.txt: flowclas_layers may not link gflags"}));
}

TEST(DependencyRule, AForbiddenEdgeIsCaught) {
  const fs::path root = ::flowclas::testing::UniqueTempPath("dependency_rule_tree");
  fs::remove_all(root);
  for (const char* d : {"graph", "losses", "eval", "data"}) fs::create_directories(root / d);
  std::ofstream(root / "graph/tensor.h") << "#include \"graph/shape.h\"\n";
  std::ofstream(root / "losses/nll.cc") << "#include \"losses/nll.h\"\n#include \"layers/flow.h\"\n";
  std::ofstream(root / "eval/metrics.cc") << "#include \"graph/parallel.h\"\n#include \"graph/tensor.h\"\n";
  std::ofstream(root / "data/reader.cc") << "#include <gflags/gflags.h>\n#include \"apps/run.h\"\n";
  const std::vector<std::string> v = Violations(root);
  EXPECT_EQ(v, (std::vector<std::string>{
                   "data/reader.cc:1: gflags belongs in apps/ and bench/ only",
                   "data/reader.cc:2: data/ may not include \"apps/run.h\"",
                   "eval/metrics.cc:2: eval/ may not include \"graph/tensor.h\"",
                   "losses/nll.cc:2: losses/ may not include \"layers/flow.h\""}));
}

}  // namespace
}  // namespace flowclas
