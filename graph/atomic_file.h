#ifndef FLOWCLAS_GRAPH_ATOMIC_FILE_H_
#define FLOWCLAS_GRAPH_ATOMIC_FILE_H_

// The one way the project writes a file that must never be seen half-written (checkpoints,
// configurations, reports, score maps, pictures): the bytes go to "<path>.tmp" in the same
// folder (parent folders created), are flushed to the disk (fsync), and the temporary file is
// then renamed over <path>. A reader, or a run killed at any moment, sees the old file or the new
// one, never a mix; a failed write (disk full, read-only folder) removes the temporary file and
// leaves the old <path> as it was.
//
//   WriteFileAtomically("runs/a/checkpoint.bin", bytes);
//   std::string tmp = TempPathFor("x.h5"); ... a C library writes tmp ...; CommitTempFile(tmp, "x.h5");
//
// Errors are std::runtime_error whose message starts with the final path and says what failed.
//
// For crash tests, FLOWCLAS_SLOW_WRITE_US=N in the environment makes every WriteFileAtomically
// sleep N microseconds per 4 KiB written, so that a kill can land inside a checkpoint write
// (tests/apps/crash_safety_test.cc). Unset, writes go out in one piece.

#include <string>
#include <string_view>

namespace flowclas {

void WriteFileAtomically(const std::string& path, std::string_view bytes);

// "<path>.tmp", after creating the parent folders of `path`.
std::string TempPathFor(const std::string& path);
// Flushes `tmp` to the disk and renames it to `path` (removing `tmp` and throwing if that fails).
void CommitTempFile(const std::string& tmp, const std::string& path);

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_ATOMIC_FILE_H_
