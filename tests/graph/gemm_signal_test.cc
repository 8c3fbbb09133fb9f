// A signal that arrives while oneDNN computes a product is handled on the thread's own stack.
// oneDNN's JIT sgemm kernels run with rsp inside a heap workspace; a signal frame written there
// corrupted the heap (docs/robustness.md, the interrupted real-data runs). Without the fix this
// test aborts in glibc ("corrupted size vs. prev_size") within a few products.
#include <gtest/gtest.h>
#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "graph/ops/gemm.h"

namespace flowclas {
namespace {

std::atomic<uintptr_t> stack_lo{0}, stack_hi{0};
std::atomic<int> handled{0}, off_stack{0};

void OnSignal(int) {
  char probe;
  const auto sp = reinterpret_cast<uintptr_t>(&probe);
  handled.fetch_add(1);
  if (sp < stack_lo.load() || sp >= stack_hi.load()) off_stack.fetch_add(1);
}

TEST(GemmSignal, HandlersDuringOneDnnProductsRunOnTheThreadsStack) {
  if (!BlasAvailable() || std::string(GemmBackendName(GemmBackend::kBlas)) != "onednn")
    GTEST_SKIP() << "float products do not go to oneDNN here";
  pthread_attr_t attr;
  void* base = nullptr;
  size_t size = 0;
  ASSERT_EQ(pthread_getattr_np(pthread_self(), &attr), 0);
  ASSERT_EQ(pthread_attr_getstack(&attr, &base, &size), 0);
  pthread_attr_destroy(&attr);
  stack_lo = reinterpret_cast<uintptr_t>(base);
  stack_hi = stack_lo + size;
  // A plain handler as std::signal installs it: no alternate stack.
  struct sigaction action, saved;
  std::memset(&action, 0, sizeof action);
  action.sa_handler = OnSignal;
  ASSERT_EQ(sigaction(SIGUSR1, &action, &saved), 0);

  // The shape of the flow's 3x3 convolutions with a 256-channel encoder (C = 128, 16 x 32 cells):
  // K = 1152, well past the kernels' on-stack limit, so they take the heap workspace.
  const int64_t m = 128, n = 512, k = 1152;
  std::vector<float> a(m * k, 0.5f), b(k * n, 0.25f), c(m * n);
  const ScopedGemmBackend blas(GemmBackend::kBlas);
  const pthread_t self = pthread_self();
  std::atomic<bool> stop{false};
  std::thread sender([&] {
    while (!stop) {
      pthread_kill(self, SIGUSR1);
      usleep(100);
    }
  });
  for (int i = 0; i < 60; ++i)
    Gemm(false, false, m, n, k, a.data(), k, b.data(), n, false, c.data(), n);
  stop = true;
  sender.join();
  sigaction(SIGUSR1, &saved, nullptr);
  // The products were right, and every signal sent meanwhile was still handled once they returned.
  for (int64_t i = 0; i < m * n; ++i) ASSERT_FLOAT_EQ(c[i], 0.125f * k) << "entry " << i;
  EXPECT_GT(handled.load(), 0);
  EXPECT_EQ(off_stack.load(), 0) << "of " << handled.load() << " signals";
  // And the heap holds: glibc checks its chunks on these.
  std::vector<std::vector<char>> blocks;
  for (int i = 0; i < 1000; ++i) blocks.emplace_back(64 + 97 * i % 5000);
}

}  // namespace
}  // namespace flowclas
