#ifndef FLOWCLAS_TRAIN_GRADIENT_REDUCER_H_
#define FLOWCLAS_TRAIN_GRADIENT_REDUCER_H_

// GradientReducer: g <- (1/N) sum_r g_r for every parameter on every rank, with the sums
// overlapping the backward (train/data_parallel.h says why the mean is the right gradient).
//
//   GradientReducer reducer(group);
//   reducer.BeginBackward(params);
//   Backward(loss, {.after_entry = [&] { reducer.AfterEntry(); }});
//   const GradientSyncTiming t = reducer.FinishBackward();   // params now hold the mean
//
// Buckets. The gradients go into one fused float buffer in REVERSE parameter order, cut into
// buckets of at least bucket_floats (the last bucket takes the rest), each summed by one
// MPI_Iallreduce. Reverse, as PyTorch DDP does: the tape runs the ops in reverse, so the last
// parameters' gradients are complete first. Each bucket also carries one float per parameter, 1
// when the rank has a gradient for it: after the sum a parameter without a gradient on every rank
// keeps none (AdamW skips it, as one process would), one with a gradient on some ranks gets the
// mean with zeros for the others. Sums of 0/1 are exact, so no collective before the buckets.
//
// When is a gradient final? The tape has no such event: a parameter used by several ops gets a
// contribution from each, and the flow's invertible backward accumulates into parameters inside
// nested passes run by one outer closure. What is cheap to know is how many contributions a
// parameter has had (Var::accumulations), and the graph of a training step is the same from step
// to step. So the reducer learns, at the end of each backward, how many contributions each
// parameter received, and in the next backward treats a parameter as final once it has received
// as many. After every entry of the outer backward (BackwardOptions::after_entry, never inside a
// nested pass, so an entry's contributions are all in) it starts the next bucket whose parameters
// are all final, in bucket order, and calls MPI_Test on the oldest running sum (Open MPI has no
// progress thread: a sum advances only inside MPI calls). The first step starts every bucket after
// the backward (nothing is learnt yet).
//
// Correct when the guess is wrong. After the backward, FinishBackward starts the buckets not yet
// started and waits for all of them; then ONE max-allreduce over the ranks of a per-bucket "redo"
// flag, which a rank sets when a parameter of a bucket it started during the backward received a
// contribution after the start (the graph changed). Every rank then sums the flagged buckets again,
// from the final gradients, blocking. The result is always the mean of the final gradients; the
// expectations are relearnt from this step.
//
// Ranks that disagree. Which buckets start during the backward, and when, is each rank's own
// (its counts may differ: a data-dependent branch, a parameter only one rank's images reach). That
// is safe because every rank starts the same buckets (the layout depends only on the parameters'
// shapes) in the same order (bucket k waits for bucket k - 1), the started sums run on their own
// communicator (dist::ProcessGroup::Pending), so they may interleave differently with the
// synchronised BatchNorm's blocking sums on different ranks, and the redo agreement and the redone
// sums are issued by every rank, every step, whatever its local flags.
//
// Threads: call everything on the thread that runs the backward and owns MPI (the after_entry hook
// runs there).

#include <chrono>
#include <cstdint>
#include <vector>

#include "dist/process_group.h"
#include "graph/variable.h"

namespace flowclas::train {

inline constexpr int64_t kBucketFloats = int64_t(1) << 22;  // 16 MiB

struct GradientSyncTiming {
  double seconds = 0;       // the reducer's own time in the step: packing and starting in the
                            // backward, and everything after it (waiting, redoing, unpacking)
  double wait_seconds = 0;  // after the backward: waiting for sums, the redo agreement and redos
  double comm_seconds = 0;  // from the first bucket's start to the last sum's end (overlapping
                            // the backward by comm_seconds - wait_seconds, roughly)
  int64_t buckets = 0;
  int64_t started_in_backward = 0;  // buckets started from after_entry, before the backward ended
  int64_t redone = 0;               // buckets summed again because the graph changed
};

class GradientReducer {
 public:
  explicit GradientReducer(const dist::ProcessGroup& group, int64_t bucket_floats = kBucketFloats);

  // Before the backward. `params` in the model's order; the same list (shapes) on every rank.
  // A list that differs from the previous step's (other Vars or shapes) is laid out afresh and
  // starts without expectations.
  void BeginBackward(const std::vector<Var<float>>& params);
  // The after_entry hook: starts the buckets that are final, advances the running sums.
  void AfterEntry();
  // After the backward: every parameter holds the mean of the ranks' final gradients.
  GradientSyncTiming FinishBackward();

 private:
  struct Bucket {
    std::vector<size_t> params;  // indices into params_, in reverse parameter order
    int64_t offset = 0;          // into buffer_: the gradients, then one has-gradient flag each
    int64_t floats = 0;
  };
  bool Final(size_t i) const;
  void Pack(const Bucket& b);
  void Start(size_t b);

  const dist::ProcessGroup& group_;
  const int64_t bucket_floats_;
  std::vector<Var<float>> params_;
  std::vector<Bucket> buckets_;
  std::vector<float> buffer_;
  std::vector<int64_t> expected_;  // contributions in the last backward; -1: not known yet
  std::vector<int64_t> base_;      // accumulations() at BeginBackward
  std::vector<int64_t> at_start_;  // accumulations() when the parameter's bucket was packed
  size_t next_ = 0;                // the next bucket to start
  size_t cursor_ = 0;              // parameters of buckets_[next_] already seen final
  size_t tested_ = 0;              // pending_[0 .. tested_) are done
  std::vector<dist::ProcessGroup::Pending> pending_;  // per bucket started, in bucket order
  std::chrono::steady_clock::time_point first_start_;
  GradientSyncTiming timing_;
};

}  // namespace flowclas::train

#endif  // FLOWCLAS_TRAIN_GRADIENT_REDUCER_H_
