#include "apps/app_main.h"

#include <gflags/gflags.h>

#include <algorithm>
#include <cstdio>
#include <exception>
#include <map>
#include <set>
#include <stdexcept>

#include "data/image_io.h"
#include "graph/process_setup.h"

// Shared by every flowclas_* binary: decoders refuse images whose header declares more pixels.
DEFINE_int64(max_image_megapixels, flowclas::data::kDefaultMaxImagePixels / 1'000'000,
             "refuse images and label maps whose header declares more than this many megapixels "
             "(checked before anything is allocated; raise it for panoramas or aerial tiles)");

namespace flowclas::apps {

namespace {

bool IsOwnFile(const std::string& file) {
  return file.find("apps/") != std::string::npos || file.find("bench/") != std::string::npos;
}

std::string FlagLine(const gflags::CommandLineFlagInfo& f) {
  std::string value = f.type == "string" ? "\"" + f.default_value + "\"" : f.default_value;
  return "  --" + f.name + " (" + f.description + ") default: " + value + "\n";
}

// The flags of this file, which every binary has.
const FlagGroup kEveryBinary = {"limits (every binary)", {"max_image_megapixels"}};

bool FlagIsSet(const char* name) {
  std::string value;
  return gflags::GetCommandLineOption(name, &value) && value == "true";
}

}  // namespace

std::vector<std::string> OwnFlags() {
  std::vector<gflags::CommandLineFlagInfo> all;
  gflags::GetAllFlags(&all);
  std::vector<std::string> own;
  for (const auto& f : all)
    if (IsOwnFile(f.filename)) own.push_back(f.name);
  return own;
}

std::string HelpText(const AppInfo& info, bool with_library_flags) {
  std::string text = info.name + ": " + info.usage + "\n";
  std::set<std::string> listed;
  std::vector<FlagGroup> groups = info.groups;
  groups.push_back(kEveryBinary);
  for (const FlagGroup& group : groups) {
    text += "\n" + group.topic + ":\n";
    for (const std::string& name : group.flags) {
      gflags::CommandLineFlagInfo f;
      if (!gflags::GetCommandLineFlagInfo(name.c_str(), &f))
        throw std::logic_error(info.name + ": help group '" + group.topic + "' names no flag --" + name);
      text += FlagLine(f);
      listed.insert(name);
    }
  }
  for (const std::string& name : OwnFlags())
    if (!listed.count(name))
      throw std::logic_error(info.name + ": flag --" + name + " is in no help group");
  if (!with_library_flags) return text;
  std::vector<gflags::CommandLineFlagInfo> all;
  gflags::GetAllFlags(&all);
  std::map<std::string, std::string> by_file;
  for (const auto& f : all)
    if (!IsOwnFile(f.filename)) by_file[f.filename] += FlagLine(f);
  text += "\nlibrary flags (logging, flag parsing):\n";
  for (const auto& [file, lines] : by_file) text += "  from " + file + ":\n" + lines;
  return text;
}

int AppMain(int argc, char** argv, const AppInfo& info, const std::function<int()>& run) {
  KeepFreedMemory();
  gflags::SetUsageMessage(info.usage);
  try {
    gflags::ParseCommandLineNonHelpFlags(&argc, &argv, true);
    const bool full = FlagIsSet("help") || FlagIsSet("helpfull");
    if (full || FlagIsSet("helpshort")) {
      std::fputs(HelpText(info, full).c_str(), stdout);
      return 0;
    }
    gflags::HandleCommandLineHelpFlags();  // --version, --helpxml, --helpon=..., --helpmatch=...
    if (FLAGS_max_image_megapixels <= 0)
      throw std::invalid_argument("--max_image_megapixels must be positive");
    data::SetMaxImagePixels(FLAGS_max_image_megapixels * 1'000'000);
    return run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", info.name.c_str(), e.what());
    return 1;
  }
}

}  // namespace flowclas::apps
