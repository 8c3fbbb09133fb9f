// oneDNN's dnnl_sgemm + any signal handled on the calling thread = a corrupted heap.
//
// oneDNN's JIT "nocopy" sgemm kernels (jit_avx512_common_gemm_f32 / jit_avx_gemm_f32 xbyak_gemm)
// run with rsp pointing into a malloc()ed workspace whenever their K block exceeds an on-stack
// limit (84 for AVX-512, 252 for AVX2 in Debian's 2.6.3: `cmp rdx,0x54; jg ...; mov rsp,[rsp+0x68]`
// in the ONEDNN_JIT_DUMP=1 dump). Linux writes a signal's frame (1-3 KB) just below rsp, i.e. over
// the heap chunks in front of the workspace. This program sends SIGUSR1 to a thread that runs
// dnnl_sgemm and records where the handler's stack was; nothing else (no OpenCV, no threads of
// oneDNN's: one OpenMP thread).
//
//   g++ -O1 -g -std=c++17 docs/repro/onednn_signal_heap.cc -o /tmp/onednn_signal_heap -ldl -pthread
//   /tmp/onednn_signal_heap          # aborts: "corrupted size vs. prev_size while consolidating"
//   /tmp/onednn_signal_heap blocked  # signals blocked around each call (graph/ops/gemm.cc): clean
//   DNNL_MAX_CPU_ISA=AVX2 /tmp/onednn_signal_heap  # the AVX2 kernel: the same
//
// Measured on Debian 12 (libdnnl2 2.6.3-1, libgomp1 12.2.0, glibc 2.36), AMD Zen 5 with AVX-512:
// unblocked it aborted in 10 of 10 runs (for M N K = 128 512 1152, 17 512 153, 128 34 512 ^T, ...);
// blocked, 0 of 10, every signal still handled. See docs/robustness.md.
#include <dlfcn.h>
#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <thread>
#include <vector>

using Sgemm = int (*)(char, char, int64_t, int64_t, int64_t, float, const float*, int64_t,
                      const float*, int64_t, float, float*, int64_t);
static uintptr_t lo, hi;  // the calling thread's stack
static std::atomic<long> handled{0}, off_stack{0};
static void OnSignal(int) {
  char probe;
  const auto sp = reinterpret_cast<uintptr_t>(&probe);
  ++handled;
  if ((sp < lo || sp >= hi) && off_stack++ == 0) {
    char msg[128];
    const int n = snprintf(msg, sizeof msg, "signal frame at %#lx, outside the stack %#lx-%#lx\n",
                           (unsigned long)sp, (unsigned long)lo, (unsigned long)hi);
    (void)!write(2, msg, n);
  }
}

int main(int argc, char** argv) {
  const bool blocked = argc > 1 && !strcmp(argv[1], "blocked");
  void* lib = dlopen("libdnnl.so.2", RTLD_NOW | RTLD_LOCAL);
  if (!lib) return fprintf(stderr, "%s\n", dlerror()), 1;
  const auto sgemm = reinterpret_cast<Sgemm>(dlsym(lib, "dnnl_sgemm"));
  reinterpret_cast<void (*)(int)>(dlsym(lib, "omp_set_num_threads"))(1);
  pthread_attr_t attr;
  void* base;
  size_t size;
  pthread_getattr_np(pthread_self(), &attr);
  pthread_attr_getstack(&attr, &base, &size);
  lo = reinterpret_cast<uintptr_t>(base), hi = lo + size;
  struct sigaction sa = {};
  sa.sa_handler = OnSignal;  // as std::signal() installs it: no SA_ONSTACK
  sigaction(SIGUSR1, &sa, nullptr);

  const int64_t m = 128, n = 512, k = 1152;  // a 3x3 convolution, 128 channels, 16 x 32 pixels
  std::vector<float> a(m * k, 0.5f), b(k * n, 0.25f), c(m * n);
  const pthread_t target = pthread_self();
  std::atomic<bool> stop{false};
  std::thread sender([&] {
    while (!stop) pthread_kill(target, SIGUSR1), usleep(200);
  });
  for (int i = 0; i < 200; ++i) {
    sigset_t all, saved;
    sigfillset(&all);
    if (blocked) pthread_sigmask(SIG_BLOCK, &all, &saved);
    sgemm('N', 'N', m, n, k, 1.f, a.data(), k, b.data(), n, 0.f, c.data(), n);
    if (blocked) pthread_sigmask(SIG_SETMASK, &saved, nullptr);  // pending ones run here
    std::vector<char> heap_check(4096 + i);  // glibc checks its chunks as they come and go
  }
  stop = true;
  sender.join();
  printf("%ld signals handled, %ld with their frame outside the thread's stack\n", handled.load(),
         off_stack.load());
  return off_stack ? 1 : 0;
}
