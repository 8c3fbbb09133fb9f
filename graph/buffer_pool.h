#ifndef FLOWCLAS_GRAPH_BUFFER_POOL_H_
#define FLOWCLAS_GRAPH_BUFFER_POOL_H_

// The buffer pool: where the memory of every large AlignedBuffer (graph/aligned_buffer.h), and so
// of every large Tensor, comes from and goes back to.
//
// A training step allocates and frees the same few hundred activation and gradient tensors, of
// the same sizes, every step. Handed back to malloc, their memory is reused only where glibc's
// free lists happen to fit the next request: the heap fragments, grows at its top, and a fresh
// page costs a page fault plus the kernel's zeroing (about 11 us on a virtual machine, against
// about 0.2 us to rewrite a mapped one: graph/process_setup.h). So a freed block of at least
// kPooledBufferBytes is kept, by size class, and the next request of that class takes it back:
// after the first step a step's requests are all served from the pool and it touches no fresh
// page (bench/train_step_peer's page_faults_per_step; docs/performance.md).
//
//   size class   the request rounded up to 1/8 of its power of two (at most 12.5 % more, 6 % on
//                average), so a tensor whose shape moves a little still finds its block
//   limit        the pool keeps at most BufferPoolLimit() bytes of free blocks (default a quarter
//                of physical memory; $FLOWCLAS_BUFFER_POOL_MIB sets it, 0 turns the pool off); a
//                block freed beyond it goes back to malloc
//   release      ReleaseCachedBuffers() gives every free block back (a long-lived program that
//                leaves a phase of large tensors behind, e.g. training before serving)
//
// Free blocks are handed out whole, by the most recently freed first (the one likeliest to be in
// cache). Any thread may allocate and free; one mutex guards the lists, taken a few hundred times
// a step. Which block a tensor gets never changes a result: every block starts on a
// kBufferAlignment boundary and kernels depend on shapes only (graph/aligned_buffer.h).
//
// Built with AddressSanitizer the pool is off: a pooled block freed and handed out again would
// hide a use after free from it.

#include <cstddef>
#include <cstdint>

namespace flowclas {

// Requests below this size go straight to malloc, which serves small blocks well.
inline constexpr std::size_t kPooledBufferBytes = std::size_t{64} << 10;

// A block of at least `bytes` aligned to kBufferAlignment: a free pooled block of its size class
// when there is one, else a new one. Throws std::bad_alloc like operator new.
void* AllocateBuffer(std::size_t bytes);
// Gives back a block of AllocateBuffer(bytes), `bytes` as requested.
void FreeBuffer(void* block, std::size_t bytes) noexcept;

struct BufferPoolStats {
  int64_t free_bytes = 0;  // held in free blocks now
  int64_t free_blocks = 0;
  int64_t reused = 0;       // requests served by a free block, ever
  int64_t allocated = 0;    // pooled-size requests that needed a new block, ever
  int64_t limit_bytes = 0;  // BufferPoolLimit()
};
BufferPoolStats GetBufferPoolStats();

// The most bytes of free blocks the pool keeps; 0 when it is off.
std::size_t BufferPoolLimit();
// Sets the limit (0 turns the pool off), giving back free blocks beyond it.
void SetBufferPoolLimit(std::size_t bytes);
// Gives every free block back to malloc.
void ReleaseCachedBuffers();

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_BUFFER_POOL_H_
