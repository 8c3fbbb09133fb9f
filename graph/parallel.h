#ifndef FLOWCLAS_GRAPH_PARALLEL_H_
#define FLOWCLAS_GRAPH_PARALLEL_H_

// ParallelFor: static, deterministic work sharing over a small persistent thread pool.
//
//   ParallelFor(num_images, [&](int64_t begin, int64_t end) {
//     for (int64_t b = begin; b < end; ++b) ProcessImage(b);
//   });
//
// [0, n) is cut into NumThreads() contiguous chunks of (almost) equal size, chunk t always going to
// thread t (the caller runs chunk 0). Make the work of each index independent of how the range is
// chunked — each index writes its own outputs, or its own partial sum that the caller adds up in
// index order afterwards — and results are bit-identical from run to run and for any thread count
// (a reduction never depends on timing or on which thread ran what).
//
// A ParallelFor issued from inside another one (or while another thread holds the pool) runs its
// whole range serially on the calling thread: nesting never deadlocks and never oversubscribes.
// The first exception thrown by a chunk is rethrown to the caller after every chunk has finished.
//
// The pool starts on first use with $FLOWCLAS_NUM_THREADS threads (including the caller) when that
// is set, else std::thread::hardware_concurrency(). SetNumThreads() resizes it; call it at
// start-up, not while ParallelFor runs.

#include <algorithm>
#include <cstdint>
#include <functional>

namespace flowclas {

// Number of threads ParallelFor uses (the caller plus the pool's workers), at least 1.
int NumThreads();
// Resizes the pool; n <= 0 means the default ($FLOWCLAS_NUM_THREADS or the core count).
void SetNumThreads(int n);

// Calls f(begin, end) on disjoint contiguous chunks covering [0, n), in parallel. A range shorter
// than 2 * min_chunk runs serially, as does any range when NumThreads() == 1.
void ParallelFor(int64_t n, const std::function<void(int64_t begin, int64_t end)>& f,
                 int64_t min_chunk = 1);

// The fewest entries of a memory-bound kernel (an element-wise op, a copy, a normalisation) worth
// a thread of their own: below this, waking a worker costs about what the loop saves.
//
//   ParallelFor(n, [&](int64_t b, int64_t e) { for (...) y[i] = f(x[i]); }, kMinParallelEntries);
constexpr int64_t kMinParallelEntries = int64_t{1} << 15;

// The min_chunk of a ParallelFor over rows of `row_size` entries each: enough rows for
// kMinParallelEntries.
inline int64_t MinChunkRows(int64_t row_size) {
  return row_size >= kMinParallelEntries ? 1 : kMinParallelEntries / std::max<int64_t>(1, row_size);
}

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_PARALLEL_H_
