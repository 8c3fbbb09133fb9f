#ifndef FLOWCLAS_APPS_APP_MAIN_H_
#define FLOWCLAS_APPS_APP_MAIN_H_

// The start-up every flowclas_* binary shares:
//   - KeepFreedMemory (graph/process_setup.h): glibc keeps freed memory, so that a step does not
//     fault the pages of the last step's tensors in afresh;
//   - gflags parses the command line;
//   - --help opens with the binary's own flags, grouped by topic (data, model, objective, ...),
//     then lists the libraries' flags (glog's logging flags); --helpshort shows exactly the
//     binary's own flags. Every flag the binary defines must be in one of its groups;
//   - any error ends the program with one line "<name>: error: <what>" and exit code 1.
//
//   int main(int argc, char** argv) {
//     return flowclas::apps::AppMain(argc, argv,
//                                    {"flowclas_infer", "scores images",
//                                     {{"input", {"checkpoint", "images"}}, {"output", {"out"}}}},
//                                    Run);
//   }

#include <functional>
#include <string>
#include <vector>

namespace flowclas::apps {

struct FlagGroup {
  std::string topic;               // "data", "model", ...
  std::vector<std::string> flags;  // flag names, in the order --help lists them
};

struct AppInfo {
  std::string name;   // the binary, e.g. "flowclas_train"
  std::string usage;  // one line: what it does
  std::vector<FlagGroup> groups;
};

int AppMain(int argc, char** argv, const AppInfo& info, const std::function<int()>& run);

// The --help / --helpshort text (exposed for tests).
std::string HelpText(const AppInfo& info, bool with_library_flags);

// The names of the flags defined in the binary's own sources (apps/, bench/), for checks.
std::vector<std::string> OwnFlags();

}  // namespace flowclas::apps

#endif  // FLOWCLAS_APPS_APP_MAIN_H_
