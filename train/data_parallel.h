#ifndef FLOWCLAS_TRAIN_DATA_PARALLEL_H_
#define FLOWCLAS_TRAIN_DATA_PARALLEL_H_

// Data-parallel training over the processes of a dist::ProcessGroup (docs/distributed.md).
//
// Each of the N ranks trains on its B/N slots of every global batch (data/train_loader.h:
// TrainLoaderOptions::shard), so the ranks together see exactly the samples one process would.
// After the backward, AverageGradients makes every rank's gradients the mean of the ranks':
//
//   g = (1/N) sum_r g_r
//
// Every loss term that is a mean over the images (L_ml: (1/B) sum_b NLL_b) then has exactly the
// gradient one process with the whole batch computes, and so has L_ce, a mean over the batch's
// valid pixels, which each rank weights by its share of them (losses/hybrid_objective.h:
// HybridInputs::ranks). Lovasz-Softmax, which sorts the errors of the pixels it is given, and
// InfoNCE on contrastive sets drawn per rank are the ranks' own, averaged, as PyTorch DDP (and so
// the official Lightning run) computes them. Every rank then takes the same AdamW step on the
// same gradients, so the parameters stay bit-identical.
//
// The gradients are packed into one float buffer in parameter order and summed in buckets of
// kBucketFloats, each an MPI_Iallreduce started as soon as it is packed; the packing of the next
// bucket overlaps the previous one's sum. They are not started during the backward: the tape runs
// closures in reverse recording order and has no per-parameter "gradient final" hook (a parameter
// shared by several ops gets contributions at several points), so the buckets go after it.
// A parameter without a gradient on some rank counts as zero there; one without a gradient on
// every rank keeps none (AdamW then skips it on every rank, as one process would).
//
// ParameterChecksum hashes the bits of every parameter; RequireInSync compares it across the
// ranks and throws RanksDivergedError naming the step when they differ.

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "dist/process_group.h"
#include "graph/variable.h"

namespace flowclas::train {

// How a TrainingRun (train/training_run.h) spreads over the ranks.
struct DataParallelOptions {
  const dist::ProcessGroup* group = nullptr;  // null or a group of one: this process alone
  int64_t check_sync_every = 100;             // steps between RequireInSync; 0 = never
};

inline constexpr int64_t kBucketFloats = int64_t(1) << 22;  // 16 MiB

struct GradientSyncTiming {
  double seconds = 0;          // packing, summing and unpacking
  double wait_seconds = 0;     // of which waiting for sums that had not finished
};

// g <- (1/N) sum_r g_r for every parameter, on every rank (see above). A group of one: no-op.
GradientSyncTiming AverageGradients(const dist::ProcessGroup& group,
                                    const std::vector<Var<float>>& params);

// Rank r's `local` (b x ...) stacked in rank order along the batch axis: N b x ..., on every rank.
Tensor<float> GatherBatch(const dist::ProcessGroup& group, const Tensor<float>& local);

class RanksDivergedError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A 64-bit FNV-1a hash of the parameters' bits, in order.
uint64_t ParameterChecksum(const std::vector<Var<float>>& params);
void RequireInSync(const dist::ProcessGroup& group, const std::vector<Var<float>>& params,
                   int64_t step);

// Whether any rank says so (a stop request seen by one rank stops all of them at the same step).
bool AnyRank(const dist::ProcessGroup& group, bool value);

}  // namespace flowclas::train

#endif  // FLOWCLAS_TRAIN_DATA_PARALLEL_H_
