#include "graph/buffer_pool.h"

#include <unistd.h>

#include <cstdlib>
#include <map>
#include <mutex>
#include <new>
#include <string>
#include <vector>

#include "graph/aligned_buffer.h"
#include "graph/warning.h"

namespace flowclas {

namespace {

// Off under AddressSanitizer (see the header: it must see every free); GCC and clang say so
// differently.
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kPoolBuilt = false;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kPoolBuilt = false;
#else
constexpr bool kPoolBuilt = true;
#endif
#else
constexpr bool kPoolBuilt = true;
#endif

// `bytes` rounded up to a multiple of 1/8 of its highest power of two.
std::size_t SizeClass(std::size_t bytes) {
  const int top = 63 - __builtin_clzll(bytes);
  const std::size_t step = std::size_t{1} << (top - 3);
  return (bytes + step - 1) / step * step;
}

void* NewBlock(std::size_t bytes) {
  return ::operator new (bytes, std::align_val_t{kBufferAlignment});
}
void DeleteBlock(void* block) noexcept {
  ::operator delete (block, std::align_val_t{kBufferAlignment});
}

std::size_t DefaultLimit() {
  if (!kPoolBuilt) return 0;
  if (const char* env = std::getenv("FLOWCLAS_BUFFER_POOL_MIB")) {
    char* end = nullptr;
    const long long mib = std::strtoll(env, &end, 10);
    if (end != env && *end == '\0' && mib >= 0) return static_cast<std::size_t>(mib) << 20;
    Warn(std::string("FLOWCLAS_BUFFER_POOL_MIB: expected a whole number of MiB (0 turns the pool "
                     "off), got '") +
         env + "'; using a quarter of physical memory");
  }
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGESIZE);
  return pages > 0 && page > 0 ? static_cast<std::size_t>(pages) * page / 4 : 0;
}

class BufferPool {
 public:
  void* Allocate(std::size_t bytes) {
    const std::size_t size = SizeClass(bytes);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = free_.find(size);
      if (it != free_.end() && !it->second.empty()) {
        void* block = it->second.back();
        it->second.pop_back();
        stats_.free_bytes -= size;
        --stats_.free_blocks;
        ++stats_.reused;
        return block;
      }
      ++stats_.allocated;
    }
    try {
      return NewBlock(size);
    } catch (const std::bad_alloc&) {
      // Free blocks of other sizes may be what malloc needs.
      ReleaseAll();
      return NewBlock(size);
    }
  }

  void Free(void* block, std::size_t bytes) noexcept {
    const std::size_t size = SizeClass(bytes);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (stats_.free_bytes + size <= limit_) {
        try {
          free_[size].push_back(block);
          stats_.free_bytes += size;
          ++stats_.free_blocks;
          return;
        } catch (const std::bad_alloc&) {  // no room for the list entry: free the block instead
        }
      }
    }
    DeleteBlock(block);
  }

  BufferPoolStats Stats() {
    std::lock_guard<std::mutex> lock(mutex_);
    BufferPoolStats s = stats_;
    s.limit_bytes = static_cast<int64_t>(limit_);
    return s;
  }
  std::size_t limit() {
    std::lock_guard<std::mutex> lock(mutex_);
    return limit_;
  }
  void SetLimit(std::size_t bytes) {
    std::vector<void*> freed;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      limit_ = kPoolBuilt ? bytes : 0;
      // Largest blocks first: the fewest frees that bring the pool under its limit.
      for (auto it = free_.rbegin();
           it != free_.rend() && stats_.free_bytes > static_cast<int64_t>(limit_); ++it)
        while (!it->second.empty() && stats_.free_bytes > static_cast<int64_t>(limit_)) {
          freed.push_back(it->second.back());
          it->second.pop_back();
          stats_.free_bytes -= it->first;
          --stats_.free_blocks;
        }
    }
    for (void* block : freed) DeleteBlock(block);
  }
  void ReleaseAll() {
    std::map<std::size_t, std::vector<void*>> freed;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      freed.swap(free_);
      stats_.free_bytes = stats_.free_blocks = 0;
    }
    for (auto& [size, blocks] : freed)
      for (void* block : blocks) DeleteBlock(block);
  }

 private:
  std::mutex mutex_;
  std::size_t limit_ = DefaultLimit();
  std::map<std::size_t, std::vector<void*>> free_;  // by size class
  BufferPoolStats stats_;
};

// Never destroyed: tensors in static storage free their blocks during exit, after any static
// pool would be gone. The process's exit gives the memory back.
BufferPool& Pool() {
  static BufferPool* pool = new BufferPool;
  return *pool;
}

}  // namespace

// Without the pool a block is exactly its request, so that ASan sees an overflow at its end.
void* AllocateBuffer(std::size_t bytes) {
  if (!kPoolBuilt || bytes < kPooledBufferBytes) return NewBlock(bytes);
  return Pool().Allocate(bytes);
}

void FreeBuffer(void* block, std::size_t bytes) noexcept {
  if (!kPoolBuilt || bytes < kPooledBufferBytes)
    DeleteBlock(block);
  else
    Pool().Free(block, bytes);
}

BufferPoolStats GetBufferPoolStats() { return Pool().Stats(); }
std::size_t BufferPoolLimit() { return Pool().limit(); }
void SetBufferPoolLimit(std::size_t bytes) { Pool().SetLimit(bytes); }
void ReleaseCachedBuffers() { Pool().ReleaseAll(); }

}  // namespace flowclas
