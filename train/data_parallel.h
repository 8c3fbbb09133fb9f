#ifndef FLOWCLAS_TRAIN_DATA_PARALLEL_H_
#define FLOWCLAS_TRAIN_DATA_PARALLEL_H_

// Data-parallel training over the processes of a dist::ProcessGroup (docs/distributed.md).
//
// Each of the N ranks trains on its B/N slots of every global batch (data/train_loader.h:
// TrainLoaderOptions::shard), so the ranks together see exactly the samples one process would.
// In the backward, every rank's gradients become the mean of the ranks':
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
// The mean is taken by a GradientReducer (train/gradient_reducer.h) from inside the backward:
// one fused float buffer in reverse parameter order, summed in buckets of kBucketFloats by
// MPI_Iallreduce, each bucket started as soon as the tape has run every op that contributed to its
// parameters in the previous step, so the sums overlap the rest of the backward from step 2 on;
// a bucket whose parameters got another contribution after its start (the graph changed) is
// summed again after the backward, so the result is always exact. A parameter without a gradient
// on some rank counts as zero there; one without a gradient on every rank keeps none (AdamW then
// skips it on every rank, as one process would).
//
// ParameterChecksum hashes the bits of every parameter; RequireInSync compares it across the
// ranks and throws RanksDivergedError naming the step when they differ.

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "dist/process_group.h"
#include "graph/variable.h"
#include "train/gradient_reducer.h"

namespace flowclas::train {

// How a TrainingRun (train/training_run.h) spreads over the ranks.
struct DataParallelOptions {
  const dist::ProcessGroup* group = nullptr;  // null or a group of one: this process alone
  int64_t check_sync_every = 100;             // steps between RequireInSync; 0 = never
  int64_t bucket_floats = kBucketFloats;      // GradientReducer's bucket size
};

// Rank r's `local` (b x ...) stacked in rank order along the batch axis: N b x ..., on every rank.
Tensor<float> GatherBatch(const dist::ProcessGroup& group, const Tensor<float>& local);

// Rank r's `local` strings after those of ranks 0 .. r-1, on rank 0 (the other ranks get an empty
// list). With the loader's shards (rank r holds slots r B/N .. (r+1) B/N - 1) the names of every
// rank's samples come out in the global batch's order, as one process lists them.
std::vector<std::string> GatherNames(const dist::ProcessGroup& group,
                                     const std::vector<std::string>& local);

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
