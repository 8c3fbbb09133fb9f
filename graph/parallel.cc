#include "graph/parallel.h"

#include <algorithm>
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

// Workers sleep on `wake_` until `generation_` changes, run their chunk of the current job and
// count down `pending_`; the caller runs chunk 0 and waits for the count to reach zero.
class ThreadPool {
 public:
  explicit ThreadPool(int num_threads) : num_threads_(std::max(1, num_threads)) {
    for (int t = 1; t < num_threads_; ++t) workers_.emplace_back([this, t] { WorkerLoop(t); });
  }
  ~ThreadPool() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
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
      std::lock_guard<std::mutex> lock(mutex_);
      job_ = &f;
      n_ = n;
      num_chunks_ = num_chunks;
      pending_ = num_chunks - 1;
      error_ = nullptr;
      ++generation_;
    }
    wake_.notify_all();
    RunChunk(0);
    std::unique_lock<std::mutex> lock(mutex_);
    done_.wait(lock, [this] { return pending_ == 0; });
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
    for (;;) {
      {
        std::unique_lock<std::mutex> lock(mutex_);
        wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
        if (stop_) return;
        seen = generation_;
        if (t >= num_chunks_) continue;  // this job has fewer chunks than threads
      }
      RunChunk(t);
      std::lock_guard<std::mutex> lock(mutex_);
      if (--pending_ == 0) done_.notify_one();
    }
  }

  const int num_threads_;
  std::vector<std::thread> workers_;
  std::mutex submit_mutex_;  // one job at a time
  std::mutex mutex_;         // guards everything below
  std::condition_variable wake_, done_;
  const std::function<void(int64_t, int64_t)>* job_ = nullptr;
  int64_t n_ = 0;
  int num_chunks_ = 0;
  int pending_ = 0;
  uint64_t generation_ = 0;
  bool stop_ = false;
  std::exception_ptr error_;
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
