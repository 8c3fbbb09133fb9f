// KeepFreedMemory: glibc keeps the memory a step frees, so the next step does not fault its pages
// in afresh.
#include "graph/process_setup.h"

#include <gtest/gtest.h>
#include <malloc.h>

#include <cstdlib>
#include <cstring>
#include <thread>

namespace flowclas {
namespace {

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kSanitizerMalloc = true;  // the sanitizer's allocator, not glibc's, serves malloc
#else
constexpr bool kSanitizerMalloc = false;
#endif

// Must run before this process starts any other thread: M_ARENA_MAX only holds if no second
// arena exists yet. This file's tests start none before it.
TEST(ProcessSetup, AWorkerThreadsFreedTensorStaysMapped) {
  if (kSanitizerMalloc) GTEST_SKIP() << "a sanitizer replaces glibc's malloc";
  KeepFreedMemory();
  // Three large activations alive at once, as in a step: more than one 64 MiB heap of a thread's
  // own arena holds, which glibc unmaps when they empty.
  constexpr size_t kBlock = size_t{40} << 20, kBlocks = 3;
  std::thread worker([] {
    void* blocks[kBlocks];
    for (void*& block : blocks) {
      block = std::malloc(kBlock);
      ASSERT_NE(block, nullptr);
      std::memset(block, 1, kBlock);  // fault its pages in
    }
    for (void* block : blocks) std::free(block);
  });
  worker.join();
  // Still the process's, free for the next step: not unmapped, not trimmed, not in a heap that
  // was deleted when it emptied.
  EXPECT_GE(mallinfo2().fordblks, kBlocks * kBlock);
}

}  // namespace
}  // namespace flowclas
