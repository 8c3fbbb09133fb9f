#ifndef FLOWCLAS_APPS_APP_MAIN_H_
#define FLOWCLAS_APPS_APP_MAIN_H_

// The start-up every flowclas_* binary shares:
//   - large tensors are freed and reallocated every step, so glibc is told to keep them out of
//     mmap (otherwise each step faults their pages in afresh);
//   - gflags parses the command line (--help lists every flag and its default);
//   - any error ends the program with one line "<name>: error: <what>" and exit code 1.
//
//   int main(int argc, char** argv) {
//     return flowclas::apps::AppMain(argc, argv, "flowclas_infer", "scores images", Run);
//   }

#include <functional>

namespace flowclas::apps {

int AppMain(int argc, char** argv, const char* name, const char* usage,
            const std::function<int()>& run);

}  // namespace flowclas::apps

#endif  // FLOWCLAS_APPS_APP_MAIN_H_
