#include "train/data_parallel.h"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <deque>

namespace flowclas::train {

namespace {

double Since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace

GradientSyncTiming AverageGradients(const dist::ProcessGroup& group,
                                    const std::vector<Var<float>>& params) {
  GradientSyncTiming timing;
  if (group.size() == 1) return timing;
  const auto start = std::chrono::steady_clock::now();
  // Which parameters have a gradient on some rank.
  std::vector<double> has(params.size());
  for (size_t i = 0; i < params.size(); ++i) has[i] = params[i].has_grad() ? 1 : 0;
  group.AllreduceMax(has.data(), static_cast<int64_t>(has.size()));
  std::vector<size_t> synced;
  int64_t total = 0;
  for (size_t i = 0; i < params.size(); ++i)
    if (has[i] > 0) {
      synced.push_back(i);
      total += params[i].value().numel();
    }
  // Pack bucket by bucket, starting each bucket's sum once it is full.
  std::vector<float> buffer(total);
  std::deque<dist::ProcessGroup::Pending> pending;
  int64_t at = 0, bucket_start = 0;
  for (size_t i : synced) {
    const Var<float>& p = params[i];
    const int64_t n = p.value().numel();
    if (p.has_grad())
      std::memcpy(buffer.data() + at, p.grad().data(), n * sizeof(float));
    else
      std::fill(buffer.data() + at, buffer.data() + at + n, 0.0f);
    at += n;
    if (at - bucket_start >= kBucketFloats) {
      pending.push_back(group.StartAllreduceSum(buffer.data() + bucket_start, at - bucket_start));
      bucket_start = at;
    }
  }
  if (at > bucket_start)
    pending.push_back(group.StartAllreduceSum(buffer.data() + bucket_start, at - bucket_start));
  const auto wait = std::chrono::steady_clock::now();
  for (auto& p : pending) p.Wait();
  timing.wait_seconds = Since(wait);
  // Unpack the mean.
  const float scale = 1.0f / static_cast<float>(group.size());
  at = 0;
  for (size_t i : synced) {
    const Var<float>& p = params[i];
    Tensor<float>& g = p.GradBuffer();
    const int64_t n = g.numel();
    for (int64_t j = 0; j < n; ++j) g[j] = buffer[at + j] * scale;
    at += n;
  }
  timing.seconds = Since(start);
  return timing;
}

Tensor<float> GatherBatch(const dist::ProcessGroup& group, const Tensor<float>& local) {
  if (group.size() == 1) return local;
  Shape shape = local.shape();
  shape[0] *= group.size();
  Tensor<float> all = Tensor<float>::Uninitialized(shape);
  group.Allgather(local.data(), local.numel(), all.data());
  return all;
}

uint64_t ParameterChecksum(const std::vector<Var<float>>& params) {
  uint64_t h = 0xcbf29ce484222325ull;
  for (const Var<float>& p : params) {
    const auto* bytes = reinterpret_cast<const unsigned char*>(p.value().data());
    const int64_t n = p.value().numel() * int64_t(sizeof(float));
    for (int64_t i = 0; i < n; ++i) h = (h ^ bytes[i]) * 0x100000001b3ull;
  }
  return h;
}

void RequireInSync(const dist::ProcessGroup& group, const std::vector<Var<float>>& params,
                   int64_t step) {
  if (group.size() == 1) return;
  const uint64_t h = ParameterChecksum(params);
  // The two 32-bit halves as doubles (exact): equal on every rank iff min == max.
  double lo[2] = {double(h >> 32), double(h & 0xffffffffu)}, hi[2] = {lo[0], lo[1]};
  group.AllreduceMin(lo, 2);
  group.AllreduceMax(hi, 2);
  if (lo[0] != hi[0] || lo[1] != hi[1])
    throw RanksDivergedError("the ranks' parameters differ after step " + std::to_string(step) +
                             " (checksum of rank " + std::to_string(group.rank()) + ": " +
                             std::to_string(h) +
                             "); the ranks no longer train one model (a non-deterministic "
                             "collective, or memory corrupted on one rank)");
}

bool AnyRank(const dist::ProcessGroup& group, bool value) {
  double v = value ? 1 : 0;
  group.AllreduceMax(&v, 1);
  return v > 0;
}

}  // namespace flowclas::train
