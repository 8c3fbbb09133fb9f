// model_io/run_folder.h: the one place that spells a run folder's layout, and the "run folder or
// checkpoint file" rule every program that reads a model follows.
#include "model_io/run_folder.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "tests/temp_path.h"

namespace flowclas::model_io {
namespace {

namespace fs = std::filesystem;

TEST(RunFolder, NamesEveryFileOfTheLayout) {
  const RunFolder run("runs/a");
  EXPECT_EQ(run.dir(), "runs/a");
  EXPECT_EQ(run.checkpoint(), "runs/a/checkpoint.bin");
  EXPECT_EQ(run.config(), "runs/a/config.json");
  EXPECT_EQ(run.log(), "runs/a/log.jsonl");
  EXPECT_EQ(run.eval_dir(), "runs/a/eval");
  EXPECT_EQ(run.infer_dir(), "runs/a/infer");
  EXPECT_EQ(run.curves(), "runs/a/curves.png");
}

TEST(RunFolder, OfTakesAFolderOrTheCheckpointFileInIt) {
  const fs::path root = ::flowclas::testing::UniqueTempPath("run_folder_of");
  fs::create_directories(root / "run");
  const RunFolder folder = RunFolder::Of((root / "run").string());
  EXPECT_EQ(folder.checkpoint(), (root / "run" / "checkpoint.bin").string());
  // A file (ours or a released .ckpt, existing or not: reading it is the loader's job) is the
  // checkpoint, and its folder is the one it sits in, where the outputs then go.
  const RunFolder file = RunFolder::Of((root / "run" / "best.ckpt").string());
  EXPECT_EQ(file.checkpoint(), (root / "run" / "best.ckpt").string());
  EXPECT_EQ(file.dir(), (root / "run").string());
  EXPECT_EQ(file.eval_dir(), (root / "run" / "eval").string());
  EXPECT_EQ(RunFolder::Of("model.ckpt").eval_dir(), "eval");  // beside a bare file name
  EXPECT_THROW(RunFolder::Of(""), std::invalid_argument);
}

TEST(RunFolder, CreateMakesANewDatedFolderAndPointsLatestAtIt) {
  const fs::path root = ::flowclas::testing::UniqueTempPath("run_folder_create");
  const RunFolder a = RunFolder::Create("", root.string(), "synthetic");
  const RunFolder b = RunFolder::Create("", root.string(), "synthetic");  // the same second, often
  EXPECT_TRUE(fs::is_directory(a.dir()));
  EXPECT_TRUE(fs::is_directory(b.dir()));
  EXPECT_NE(a.dir(), b.dir());
  const std::string name = fs::path(a.dir()).filename().string();
  EXPECT_EQ(name.size() >= 25 ? name.substr(15, 10) : name, "-synthetic") << name;  // date-time-tag
  EXPECT_EQ(fs::read_symlink(root / "latest"), fs::path(b.dir()).filename());
  // A named folder is created as it is, and latest stays where it was.
  const RunFolder named = RunFolder::Create((root / "mine").string(), root.string(), "x");
  EXPECT_EQ(named.dir(), (root / "mine").string());
  EXPECT_TRUE(fs::is_directory(named.dir()));
  EXPECT_EQ(fs::read_symlink(root / "latest"), fs::path(b.dir()).filename());
}

TEST(RunFolder, CreateNamesTheFolderItCannotMake) {
  const fs::path root = ::flowclas::testing::UniqueTempPath("run_folder_blocked");
  fs::create_directories(root);
  WriteJsonFile((root / "file").string(), nlohmann::json::object());  // a file where a folder goes
  try {
    RunFolder::Create((root / "file" / "run").string(), root.string(), "x");
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find((root / "file" / "run").string()), std::string::npos)
        << e.what();
  }
}

TEST(JsonFiles, RoundTripAndNameTheFileAtFault) {
  const fs::path root = ::flowclas::testing::UniqueTempPath("run_folder_json");
  fs::create_directories(root);
  const std::string path = (root / "config.json").string();
  WriteJsonFile(path, {{"a", 1}, {"b", {1, 2}}});
  EXPECT_EQ(ReadJsonFile(path), (nlohmann::json{{"a", 1}, {"b", {1, 2}}}));
  std::ofstream(root / "bad.json") << "{\"a\": ";
  for (const std::string& bad : {(root / "bad.json").string(), (root / "absent.json").string()}) {
    try {
      ReadJsonFile(bad);
      FAIL() << bad;
    } catch (const std::runtime_error& e) {
      EXPECT_EQ(std::string(e.what()).rfind(bad + ": ", 0), 0u) << e.what();
    }
  }
}

}  // namespace
}  // namespace flowclas::model_io
