#include "graph/parallel.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <exception>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace flowclas {
namespace {

// True on a thread while it runs a ParallelFor chunk: nested calls then run serially.
thread_local bool in_parallel_region = false;

// How long a thread spins on the job counter before it sleeps on a condition variable. Waking a
// sleeping thread is a futex round trip through the kernel, tens of microseconds on a VM, and a
// training step issues thousands of ParallelFor calls, most of them a few hundred microseconds
// long: spinning through the short gaps between them keeps both cores busy. Past this bound the
// thread sleeps, so an idle pool costs nothing.
constexpr auto kSpin = std::chrono::microseconds(200);

inline void CpuRelax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#elif defined(__aarch64__)
  asm volatile("yield");
#endif
}

// Spins until done() holds or kSpin has passed; returns done().
template <typename Done>
bool SpinUntil(const Done& done) {
  if (done()) return true;
  const auto deadline = std::chrono::steady_clock::now() + kSpin;
  for (int i = 1;; ++i) {
    CpuRelax();
    if (done()) return true;
    if (i % 64 == 0 && std::chrono::steady_clock::now() > deadline) return false;
  }
}

// A job is published by bumping `generation_` (release) after its fields are written. Each worker
// spins, then sleeps on `wake_`, until the generation changes, runs its chunk (if the job has one
// for it) and counts down `pending_`; the caller runs chunk 0 and spins, then sleeps on `done_`,
// until the count reaches zero. Every worker counts down every job, even one without a chunk
// for it, so no worker can still be reading a job's fields when the next one is written.
class ThreadPool {
 public:
  explicit ThreadPool(int num_threads) : num_threads_(std::max(1, num_threads)) {
    for (int t = 1; t < num_threads_; ++t) workers_.emplace_back([this, t] { WorkerLoop(t); });
  }
  ~ThreadPool() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_.store(true, std::memory_order_release);
    }
    wake_.notify_all();
    for (std::thread& w : workers_) w.join();
  }

  int num_threads() const { return num_threads_; }

  // Returns false (and does nothing) when another thread is using the pool.
  bool TryRun(int64_t n, int num_chunks, const std::function<void(int64_t, int64_t)>& f) {
    std::unique_lock<std::mutex> submit(submit_mutex_, std::try_to_lock);
    if (!submit.owns_lock()) return false;
    {
      std::lock_guard<std::mutex> lock(mutex_);  // a worker about to sleep sees the new generation
      job_ = &f;
      n_ = n;
      num_chunks_ = num_chunks;
      error_ = nullptr;
      pending_.store(num_threads_ - 1, std::memory_order_relaxed);
      generation_.fetch_add(1, std::memory_order_release);
    }
    wake_.notify_all();
    RunChunk(0);
    auto finished = [this] { return pending_.load(std::memory_order_acquire) == 0; };
    if (!SpinUntil(finished)) {
      std::unique_lock<std::mutex> lock(mutex_);
      done_.wait(lock, finished);
    }
    job_ = nullptr;
    if (error_) std::rethrow_exception(error_);
    return true;
  }

 private:
  void RunChunk(int t) {
    // Chunk t is [t * n / c, (t + 1) * n / c): sizes differ by at most one.
    const int64_t begin = n_ * t / num_chunks_, end = n_ * (t + 1) / num_chunks_;
    in_parallel_region = true;
    try {
      if (begin < end) (*job_)(begin, end);
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!error_) error_ = std::current_exception();
    }
    in_parallel_region = false;
  }

  void WorkerLoop(int t) {
    uint64_t seen = 0;
    auto ready = [&] {
      return stop_.load(std::memory_order_acquire) ||
             generation_.load(std::memory_order_acquire) != seen;
    };
    for (;;) {
      if (!SpinUntil(ready)) {
        std::unique_lock<std::mutex> lock(mutex_);
        wake_.wait(lock, ready);
      }
      if (stop_.load(std::memory_order_acquire)) return;
      seen = generation_.load(std::memory_order_acquire);
      if (t < num_chunks_) RunChunk(t);
      if (pending_.fetch_sub(1, std::memory_order_acq_rel) == 1) {
        std::lock_guard<std::mutex> lock(mutex_);  // the caller checks under it before sleeping
        done_.notify_one();
      }
    }
  }

  const int num_threads_;
  std::vector<std::thread> workers_;
  std::mutex submit_mutex_;  // one job at a time
  std::mutex mutex_;         // guards the sleeping (wake_, done_) and error_
  std::condition_variable wake_, done_;
  // The current job: written before `generation_` is bumped, read by workers after they see it.
  const std::function<void(int64_t, int64_t)>* job_ = nullptr;
  int64_t n_ = 0;
  int num_chunks_ = 0;
  std::exception_ptr error_;
  std::atomic<int> pending_{0};
  std::atomic<uint64_t> generation_{0};
  std::atomic<bool> stop_{false};
};

int DefaultThreads() {
  if (const char* env = std::getenv("FLOWCLAS_NUM_THREADS")) {
    const int n = std::atoi(env);
    if (n > 0) return n;
  }
  return std::max(1u, std::thread::hardware_concurrency());
}

std::mutex pool_mutex;  // guards `pool` itself (creation and resizing)
std::unique_ptr<ThreadPool> pool;

ThreadPool& Pool() {
  std::lock_guard<std::mutex> lock(pool_mutex);
  if (!pool) pool = std::make_unique<ThreadPool>(DefaultThreads());
  return *pool;
}

}  // namespace

int NumThreads() { return Pool().num_threads(); }

void SetNumThreads(int n) {
  std::lock_guard<std::mutex> lock(pool_mutex);
  pool.reset();  // joins the old workers first
  pool = std::make_unique<ThreadPool>(n > 0 ? n : DefaultThreads());
}

void ParallelFor(int64_t n, const std::function<void(int64_t, int64_t)>& f, int64_t min_chunk) {
  if (n <= 0) return;
  ThreadPool& p = Pool();
  const int64_t max_chunks = n / std::max<int64_t>(1, min_chunk);
  const int chunks = static_cast<int>(std::min<int64_t>(p.num_threads(), max_chunks));
  if (chunks <= 1 || in_parallel_region || !p.TryRun(n, chunks, f)) f(0, n);
}

}  // namespace flowclas
