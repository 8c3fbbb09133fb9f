// ParallelFor: coverage of every index, nesting, exceptions, concurrent callers, resizing.
#include "graph/parallel.h"

#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <thread>
#include <vector>

namespace flowclas {
namespace {

// Restores the default pool size when a test changes it.
class Parallel : public ::testing::Test {
 protected:
  void TearDown() override { SetNumThreads(0); }
};

TEST_F(Parallel, ForVisitsEveryIndexExactlyOnceInContiguousChunks) {
  for (int threads : {1, 2, 3, 5}) {
    SetNumThreads(threads);
    EXPECT_EQ(NumThreads(), threads);
    for (int64_t n : {1, 2, 3, 7, 100, 1001}) {
      std::vector<std::atomic<int>> hits(n);
      std::atomic<int> chunks{0};
      ParallelFor(n, [&](int64_t begin, int64_t end) {
        EXPECT_LT(begin, end);
        ++chunks;
        for (int64_t i = begin; i < end; ++i) ++hits[i];
      });
      for (int64_t i = 0; i < n; ++i) ASSERT_EQ(hits[i].load(), 1) << "n " << n << " index " << i;
      EXPECT_EQ(chunks.load(), std::min<int64_t>(n, threads)) << "n " << n;
    }
  }
}

TEST_F(Parallel, ForMinChunkKeepsSmallRangesSerial) {
  SetNumThreads(2);
  std::atomic<int> chunks{0};
  ParallelFor(
      10, [&](int64_t, int64_t) { ++chunks; }, 8);
  EXPECT_EQ(chunks.load(), 1);
}

TEST_F(Parallel, ForNestedCallsRunSeriallyAndComplete) {
  SetNumThreads(2);
  std::vector<std::atomic<int>> hits(6 * 50);
  ParallelFor(6, [&](int64_t b0, int64_t b1) {
    for (int64_t b = b0; b < b1; ++b)
      ParallelFor(50, [&](int64_t i0, int64_t i1) {
        for (int64_t i = i0; i < i1; ++i) ++hits[b * 50 + i];
      });
  });
  for (auto& h : hits) ASSERT_EQ(h.load(), 1);
}

TEST_F(Parallel, ForRethrowsAChunksException) {
  SetNumThreads(2);
  EXPECT_THROW(ParallelFor(2,
                           [](int64_t begin, int64_t) {
                             if (begin == 1) throw std::runtime_error("chunk 1 failed");
                           }),
               std::runtime_error);
  // The pool is still usable afterwards.
  std::atomic<int> sum{0};
  ParallelFor(4, [&](int64_t b, int64_t e) { sum += static_cast<int>(e - b); });
  EXPECT_EQ(sum.load(), 4);
}

TEST_F(Parallel, ForConcurrentCallersFromTwoThreadsBothFinish) {
  SetNumThreads(2);
  std::vector<std::atomic<int>> hits(2 * 1000);
  auto work = [&](int which) {
    for (int rep = 0; rep < 200; ++rep)
      ParallelFor(1000, [&](int64_t b, int64_t e) {
        for (int64_t i = b; i < e; ++i) ++hits[which * 1000 + i];
      });
  };
  std::thread other(work, 1);
  work(0);
  other.join();
  for (auto& h : hits) ASSERT_EQ(h.load(), 200);
}

}  // namespace
}  // namespace flowclas
