#ifndef FLOWCLAS_EVAL_ATOMIC_FILE_H_
#define FLOWCLAS_EVAL_ATOMIC_FILE_H_

// Writing an output file so that nothing already there is ever left half-written: the bytes go
// to "<path>.tmp" (parent folders created), which is then renamed over <path>.
//
//   WriteFileAtomically("report/metrics.md", markdown);
//   std::string tmp = TempPathFor("x.h5"); ... write tmp with a C library ...;
//   CommitTempFile(tmp, "x.h5");
//
// Errors are std::runtime_error starting with the final path.

#include <string>

namespace flowclas::eval {

void WriteFileAtomically(const std::string& path, const std::string& bytes);

// "<path>.tmp", after creating the parent folders of `path`.
std::string TempPathFor(const std::string& path);
// Renames `tmp` to `path` (removing `tmp` and throwing if that fails).
void CommitTempFile(const std::string& tmp, const std::string& path);

}  // namespace flowclas::eval

#endif  // FLOWCLAS_EVAL_ATOMIC_FILE_H_
