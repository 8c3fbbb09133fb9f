// The buffer pool (graph/buffer_pool.h): a freed large block serves the next request of its size
// class, small ones go to malloc, the limit and the release hold, and a repeated forward and
// backward pass stops allocating after its first round.
#include "graph/buffer_pool.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <thread>
#include <vector>

#include "graph/aligned_buffer.h"
#include "graph/ops/conv2d.h"
#include "graph/ops/elementwise.h"
#include "graph/ops/norm_layers.h"
#include "graph/ops/pointwise.h"
#include "graph/ops/reduce.h"
#include "graph/tape.h"

namespace flowclas {
namespace {

// Skips a test when the pool is off: built with AddressSanitizer, or $FLOWCLAS_BUFFER_POOL_MIB=0.
#define SKIP_UNLESS_POOLED()                                               \
  if (BufferPoolLimit() == 0)                                              \
  GTEST_SKIP() << "the buffer pool is off (an AddressSanitizer build, or " \
                  "FLOWCLAS_BUFFER_POOL_MIB=0): nothing is pooled to test"

constexpr std::size_t kMiB = std::size_t{1} << 20;

TEST(BufferPool, FreedBlockServesTheNextRequestOfItsSizeClass) {
  SKIP_UNLESS_POOLED();
  ReleaseCachedBuffers();
  const BufferPoolStats before = GetBufferPoolStats();
  void* a = AllocateBuffer(kMiB + 1);
  FreeBuffer(a, kMiB + 1);
  EXPECT_EQ(GetBufferPoolStats().free_blocks, 1);
  // 1 MiB + 1 and 1 MiB + 100 KiB both round up to 1 MiB + 128 KiB.
  void* b = AllocateBuffer(kMiB + (100 << 10));
  EXPECT_EQ(b, a);
  const BufferPoolStats after = GetBufferPoolStats();
  EXPECT_EQ(after.reused - before.reused, 1);
  EXPECT_EQ(after.allocated - before.allocated, 1);
  EXPECT_EQ(after.free_blocks, 0);
  // The next class up (1 MiB + 256 KiB) gets a block of its own.
  void* c = AllocateBuffer(kMiB + (129 << 10));
  EXPECT_NE(c, b);
  FreeBuffer(b, kMiB + (100 << 10));
  FreeBuffer(c, kMiB + (129 << 10));
  EXPECT_EQ(GetBufferPoolStats().free_bytes, static_cast<int64_t>(9 * kMiB / 8 + 10 * kMiB / 8));
  ReleaseCachedBuffers();
  EXPECT_EQ(GetBufferPoolStats().free_bytes, 0);
  EXPECT_EQ(GetBufferPoolStats().free_blocks, 0);
}

TEST(BufferPool, SmallRequestsAreNotPooled) {
  SKIP_UNLESS_POOLED();
  ReleaseCachedBuffers();
  const BufferPoolStats before = GetBufferPoolStats();
  void* a = AllocateBuffer(kPooledBufferBytes - 1);
  FreeBuffer(a, kPooledBufferBytes - 1);
  const BufferPoolStats after = GetBufferPoolStats();
  EXPECT_EQ(after.free_blocks, 0);
  EXPECT_EQ(after.allocated, before.allocated);
}

TEST(BufferPool, EveryBlockIsAligned) {
  for (std::size_t bytes : {std::size_t{1}, std::size_t{100}, kPooledBufferBytes - 4,
                            kPooledBufferBytes, kMiB + 12, 5 * kMiB + 3}) {
    void* p = AllocateBuffer(bytes);
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(p) % kBufferAlignment, 0u) << bytes << " bytes";
    FreeBuffer(p, bytes);
  }
}

TEST(BufferPool, LimitBoundsTheFreeBlocksAndZeroTurnsThePoolOff) {
  SKIP_UNLESS_POOLED();
  const std::size_t limit = BufferPoolLimit();
  ReleaseCachedBuffers();
  std::vector<void*> blocks;
  for (int i = 0; i < 4; ++i) blocks.push_back(AllocateBuffer(kMiB));
  SetBufferPoolLimit(2 * kMiB + kMiB / 2);
  for (void* p : blocks) FreeBuffer(p, kMiB);
  EXPECT_EQ(GetBufferPoolStats().free_blocks, 2);  // the other two went back to malloc
  SetBufferPoolLimit(kMiB);                        // lowering the limit gives back the excess
  EXPECT_EQ(GetBufferPoolStats().free_blocks, 1);
  SetBufferPoolLimit(0);
  EXPECT_EQ(GetBufferPoolStats().free_blocks, 0);
  void* p = AllocateBuffer(kMiB);
  FreeBuffer(p, kMiB);
  EXPECT_EQ(GetBufferPoolStats().free_blocks, 0);
  EXPECT_EQ(BufferPoolLimit(), 0u);
  SetBufferPoolLimit(limit);
  EXPECT_EQ(GetBufferPoolStats().limit_bytes, static_cast<int64_t>(limit));
}

// Threads allocating and freeing at once (ThreadSanitizer's CI run checks the locking).
TEST(BufferPool, ThreadsShareIt) {
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([t] {
      std::mt19937 rng(t);
      for (int i = 0; i < 200; ++i) {
        const std::size_t bytes = kPooledBufferBytes + rng() % (4 * kMiB);
        auto* p = static_cast<unsigned char*>(AllocateBuffer(bytes));
        p[0] = p[bytes - 1] = static_cast<unsigned char>(i);
        FreeBuffer(p, bytes);
      }
    });
  for (std::thread& t : threads) t.join();
  SUCCEED();
}

// The point of the pool: the same forward and backward, run again, allocates no new block.
TEST(BufferPool, RepeatedTrainingPassAllocatesNothingAfterItsFirst) {
  SKIP_UNLESS_POOLED();
  std::mt19937_64 rng(7);
  std::normal_distribution<float> n(0.f, 1.f);
  Tensor<float> x_value(Shape{2, 16, 32, 64}), w_value(Shape{16, 16, 3, 3});
  const Var<float> gamma(Tensor<float>(Shape{16}, 1.f)), beta(Tensor<float>(Shape{16}));
  for (int64_t i = 0; i < x_value.numel(); ++i) x_value[i] = n(rng);
  for (int64_t i = 0; i < w_value.numel(); ++i) w_value[i] = 0.1f * n(rng);
  Var<float> w = Var<float>::Parameter(w_value);
  auto pass = [&] {
    Var<float> x(x_value);
    Var<float> h = Conv2d(GroupNormRelu(x, gamma, beta), w);
    Var<float> loss = Mean(Square(Add(h, x)));
    w.ZeroGrad();
    Backward(loss);
  };
  pass();
  const int64_t after_first = GetBufferPoolStats().allocated;
  for (int i = 0; i < 3; ++i) pass();
  EXPECT_EQ(GetBufferPoolStats().allocated, after_first);
}

}  // namespace
}  // namespace flowclas
