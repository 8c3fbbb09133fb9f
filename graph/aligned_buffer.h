#ifndef FLOWCLAS_GRAPH_ALIGNED_BUFFER_H_
#define FLOWCLAS_GRAPH_ALIGNED_BUFFER_H_

// AlignedBuffer<S>: the storage of every Tensor and of every scratch buffer a kernel hands to
// Eigen or to the GEMM libraries, starting on a 64-byte boundary (a cache line, one AVX-512
// register), whatever the build's EIGEN_MAX_ALIGN_BYTES and whatever malloc returns.
//
// Why it matters: one computation on one input must give one result, wherever the heap puts its
// buffers. A vectorised loop over a buffer whose address is not known at compile time splits it
// by the address: Eigen's loops over a Map (sums, maxima, exp, tanh, erf) do the entries before
// the first aligned one with scalar code and the rest with packets. The scalar and packet exp,
// tanh and erf round differently, and a sum's order changes with the split, so the same data at
// another address mod 64 gave another result in the last bits: the DINOv2 ViT differed from run
// to run (address-space randomisation), and two calls of one forward in one process differed
// (issue 28, docs/robustness.md). glibc's malloc aligns to 16 bytes only, which is the packet
// size of SSE but a quarter of AVX-512's.
//
// With every buffer aligned, a kernel's pointers are the buffer's start plus offsets that depend
// only on shapes, so its split, and hence its result, is the same in every run, at any
// environment size and heap layout. A stack array a kernel vectorises over takes
// `alignas(kBufferAlignment)` for the same reason (the main thread's stack moves with the size of
// the environment).
//
//   AlignedBuffer<float> scratch(n);          // n floats, uninitialised (no memset)
//   AlignedBuffer<float> acc(n, 0.f);         // n zeros
//
// Large buffers come from, and go back to, the buffer pool (graph/buffer_pool.h), so that a
// training step after the first reuses the memory of the one before.
//
// An element made without a value is default-initialised rather than value-initialised: a float
// or double is left as the memory held it, while a jet's own constructor still zeroes it. Every
// other construction is that of std::vector.

#include <cstddef>
#include <new>
#include <utility>
#include <vector>

#include "graph/buffer_pool.h"

namespace flowclas {

inline constexpr std::size_t kBufferAlignment = 64;

template <typename S>
struct AlignedAllocator {
  using value_type = S;
  static_assert(alignof(S) <= kBufferAlignment);

  AlignedAllocator() = default;
  template <typename U>
  AlignedAllocator(const AlignedAllocator<U>&) noexcept {}

  S* allocate(std::size_t n) { return static_cast<S*>(AllocateBuffer(n * sizeof(S))); }
  void deallocate(S* p, std::size_t n) noexcept { FreeBuffer(p, n * sizeof(S)); }

  template <typename U>
  void construct(U* p) {
    ::new (static_cast<void*>(p)) U;
  }
  template <typename U, typename... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }

  template <typename U>
  bool operator==(const AlignedAllocator<U>&) const noexcept {
    return true;
  }
  template <typename U>
  bool operator!=(const AlignedAllocator<U>&) const noexcept {
    return false;
  }
};

template <typename S>
using AlignedBuffer = std::vector<S, AlignedAllocator<S>>;

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_ALIGNED_BUFFER_H_
