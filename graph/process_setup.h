#ifndef FLOWCLAS_GRAPH_PROCESS_SETUP_H_
#define FLOWCLAS_GRAPH_PROCESS_SETUP_H_

// KeepFreedMemory: the malloc settings for a program that trains or runs models. Call it first
// thing in main(), before any thread starts: every flowclas_* binary does (apps/app_main.cc).
// The installed package (include/flowclas) does not export it; a program of your own gets the
// same with the three mallopt() calls of process_setup.cc, or with
// GLIBC_TUNABLES=glibc.malloc.arena_max=1 in its environment for the part that matters most.
//
// A training step frees and reallocates the same large tensors every step. By default glibc gives
// them back to the kernel: blocks above its mmap threshold are unmapped on free, and a worker
// thread's own arena (heaps of 64 MiB) unmaps a heap when it empties. The next step then faults
// every page in afresh, and the kernel zeroes each one. On a virtual machine that is slow: a
// fresh page costs about 11 us here (0.34 GB/s, against 18 GB/s for memory already mapped): a
// real-data training step (ESPNetv2 features, batch 4, 2 threads) takes 5.3-10 s with glibc's
// defaults and 5.0 s with these settings (docs/performance.md).
//
// So: no mmap below 1 GiB, no trimming below 1 GiB free, and one arena for every thread (the
// setting holds only if no second arena exists yet, hence "before any thread starts"). The cost
// is memory: the process keeps its peak footprint until it exits.
//
// Tensors' own large buffers no longer depend on these settings: they come from the buffer pool
// (graph/buffer_pool.h), which keeps them for the next step by size class, whatever malloc
// does. These settings still cover everything else (small blocks, Eigen's and oneDNN's
// temporaries, OpenCV's images, the data loader's buffers).

namespace flowclas {

void KeepFreedMemory();

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_PROCESS_SETUP_H_
