#include "train/data_parallel.h"

#include <nlohmann/json.hpp>

namespace flowclas::train {

Tensor<float> GatherBatch(const dist::ProcessGroup& group, const Tensor<float>& local) {
  if (group.size() == 1) return local;
  Shape shape = local.shape();
  shape[0] *= group.size();
  Tensor<float> all = Tensor<float>::Uninitialized(shape);
  group.Allgather(local.data(), local.numel(), all.data());
  return all;
}

std::vector<std::string> GatherNames(const dist::ProcessGroup& group,
                                     const std::vector<std::string>& local) {
  if (group.size() == 1) return local;
  // Each rank's list as a JSON array: the log line holds the names as JSON strings anyway.
  std::vector<std::string> all;
  for (const std::string& names : group.GatherToRoot(nlohmann::json(local).dump()))
    for (const nlohmann::json& name : nlohmann::json::parse(names))
      all.push_back(name.get<std::string>());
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
