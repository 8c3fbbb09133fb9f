#ifndef FLOWCLAS_TESTS_GRAPH_THREAD_COUNT_H_
#define FLOWCLAS_TESTS_GRAPH_THREAD_COUNT_H_

// The parallel kernels' promise (graph/parallel.h): the same bits for any thread count.
//
//   ExpectSameForAnyThreadCount([&] {
//     return ValueAndGrads({x, w, b}, [](const std::vector<Var<float>>& in) {
//       return GroupNorm(in[0], in[1], in[2], 1);
//     });
//   });
//
// runs the computation at 1, 2 and 3 threads and expects every tensor it returns to equal the
// serial run's bit for bit. Bit equality is the promise here, and it holds on every x86-64 CPU
// with oneDNN's and Eigen's products, because each run does the same arithmetic in the same order:
// ParallelFor hands each thread whole outputs (rows, planes, pixel blocks), never a part of a
// sum, and a reduction over chunks is added up in index order afterwards (graph/parallel.h);
// ParallelGemm gives each thread whole blocks of C, each element one product over the full k,
// with the libraries kept single-threaded (graph/ops/gemm.h). The backend is the same in every
// run (it is chosen once per process), and every tensor and scratch buffer is 64-byte aligned
// (graph/aligned_buffer.h), so no kernel's path depends on where the heap put a run's buffers.
// OpenBLAS ($FLOWCLAS_SGEMM=openblas) keeps it for the kernels without products only: its
// products over blocks of C of another width round differently in the last bits (a Conv2d at 1
// and 2 threads: 140-433 of 4352-8192 outputs differ; docs/design-notes.md).
//
// ValueAndGrads tapes an op on Parameters made from its inputs and runs the backward from a fixed
// random seed: it returns the output and every input's gradient. Use inputs of at least
// LargeShape() so that the parallel paths really run.

#include <gtest/gtest.h>

#include <cstring>
#include <functional>
#include <vector>

#include "graph/parallel.h"
#include "graph/tape.h"
#include "tests/gradcheck.h"

namespace flowclas {
namespace testing {

// 98304 entries: three chunks of kMinParallelEntries, so three threads all get work.
inline Shape LargeShape() { return Shape{4, 16, 32, 48}; }

inline std::vector<Tensor<float>> ValueAndGrads(
    const std::vector<Tensor<double>>& inputs,
    const std::function<Var<float>(const std::vector<Var<float>>&)>& op) {
  std::vector<Var<float>> vars;
  for (const Tensor<double>& x : inputs) vars.push_back(Var<float>::Parameter(Cast<float>(x)));
  const Var<float> y = op(vars);
  Backward(y, Cast<float>(RandomNormal(y.shape(), 99)));
  std::vector<Tensor<float>> out{y.value()};
  for (const Var<float>& v : vars) out.push_back(v.grad());
  return out;
}

inline void ExpectSameForAnyThreadCount(
    const std::function<std::vector<Tensor<float>>()>& compute) {
  const int saved = NumThreads();
  SetNumThreads(1);
  const std::vector<Tensor<float>> serial = compute();
  for (int threads : {2, 3}) {
    SetNumThreads(threads);
    const std::vector<Tensor<float>> parallel = compute();
    ASSERT_EQ(parallel.size(), serial.size());
    for (size_t t = 0; t < serial.size(); ++t) {
      ASSERT_TRUE(serial[t].defined()) << "result " << t << " is missing";
      ASSERT_EQ(parallel[t].shape(), serial[t].shape()) << "result " << t;
      for (int64_t i = 0; i < serial[t].numel(); ++i)
        ASSERT_EQ(std::memcmp(&parallel[t][i], &serial[t][i], sizeof(float)), 0)
            << "result " << t << " entry " << i << " at " << threads << " threads: "
            << parallel[t][i] << " vs " << serial[t][i] << " serially";
    }
  }
  SetNumThreads(saved);
}

}  // namespace testing
}  // namespace flowclas

#endif  // FLOWCLAS_TESTS_GRAPH_THREAD_COUNT_H_
