#include "train/gradient_reducer.h"

#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <string>

namespace flowclas::train {

namespace {

double Since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

bool SameParameters(const std::vector<Var<float>>& a, const std::vector<Var<float>>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (a[i].node() != b[i].node() || a[i].shape() != b[i].shape()) return false;
  return true;
}

}  // namespace

GradientReducer::GradientReducer(const dist::ProcessGroup& group, int64_t bucket_floats)
    : group_(group), bucket_floats_(bucket_floats) {
  if (bucket_floats < 1)
    throw std::invalid_argument("GradientReducer: bucket_floats must be positive, got " +
                                std::to_string(bucket_floats));
}

void GradientReducer::BeginBackward(const std::vector<Var<float>>& params) {
  if (!SameParameters(params, params_)) {
    params_ = params;
    buckets_.clear();
    int64_t at = 0;
    for (size_t k = params_.size(); k-- > 0;) {
      if (buckets_.empty() ||
          buckets_.back().floats - int64_t(buckets_.back().params.size()) >= bucket_floats_)
        buckets_.push_back({{}, at, 0});
      Bucket& b = buckets_.back();
      b.params.push_back(k);
      b.floats += params_[k].numel() + 1;
      at += params_[k].numel() + 1;
    }
    buffer_.assign(at, 0.0f);
    expected_.assign(params_.size(), -1);
    at_start_.assign(params_.size(), 0);
  }
  base_.resize(params_.size());
  for (size_t i = 0; i < params_.size(); ++i) base_[i] = params_[i].accumulations();
  pending_.clear();
  next_ = cursor_ = tested_ = 0;
  timing_ = GradientSyncTiming();
  timing_.buckets = static_cast<int64_t>(buckets_.size());
}

bool GradientReducer::Final(size_t i) const {
  return expected_[i] >= 0 && params_[i].accumulations() - base_[i] >= expected_[i];
}

void GradientReducer::Pack(const Bucket& b) {
  float* at = buffer_.data() + b.offset;
  float* has = at + b.floats - int64_t(b.params.size());
  for (size_t i : b.params) {
    const Var<float>& p = params_[i];
    const int64_t n = p.numel();
    if (p.has_grad())
      std::memcpy(at, p.grad().data(), n * sizeof(float));
    else
      std::fill(at, at + n, 0.0f);
    *has++ = p.has_grad() ? 1.0f : 0.0f;
    at += n;
    at_start_[i] = p.accumulations();
  }
}

void GradientReducer::Start(size_t b) {
  if (pending_.empty()) first_start_ = std::chrono::steady_clock::now();
  Pack(buckets_[b]);
  pending_.push_back(
      group_.StartAllreduceSum(buffer_.data() + buckets_[b].offset, buckets_[b].floats));
}

void GradientReducer::AfterEntry() {
  const auto start = std::chrono::steady_clock::now();
  while (next_ < buckets_.size()) {
    const std::vector<size_t>& params = buckets_[next_].params;
    while (cursor_ < params.size() && Final(params[cursor_])) ++cursor_;
    if (cursor_ < params.size()) break;
    Start(next_++);
    cursor_ = 0;
    ++timing_.started_in_backward;
  }
  while (tested_ < pending_.size() && pending_[tested_].Test()) ++tested_;
  timing_.seconds += Since(start);
}

GradientSyncTiming GradientReducer::FinishBackward() {
  const auto start = std::chrono::steady_clock::now();
  while (next_ < buckets_.size()) Start(next_++);
  const auto wait = std::chrono::steady_clock::now();
  for (auto& p : pending_) p.Wait();
  // A bucket started during the backward is stale when one of its parameters got a contribution
  // after it was packed; every rank redoes the buckets any rank flags.
  std::vector<double> redo(buckets_.size(), 0.0);
  for (size_t b = 0; b < size_t(timing_.started_in_backward); ++b)
    for (size_t i : buckets_[b].params)
      if (params_[i].accumulations() != at_start_[i]) redo[b] = 1;
  group_.AllreduceMax(redo.data(), static_cast<int64_t>(redo.size()));
  for (size_t b = 0; b < buckets_.size(); ++b) {
    if (redo[b] == 0) continue;
    Pack(buckets_[b]);
    group_.AllreduceSum(buffer_.data() + buckets_[b].offset, buckets_[b].floats);
    ++timing_.redone;
  }
  timing_.wait_seconds = Since(wait);
  timing_.comm_seconds = Since(pending_.empty() ? wait : first_start_);
  // What this backward contributed is what the next one is expected to.
  for (size_t i = 0; i < params_.size(); ++i) expected_[i] = params_[i].accumulations() - base_[i];
  // Unpack the mean; a parameter no rank has a gradient for keeps none.
  const float scale = 1.0f / static_cast<float>(group_.size());
  for (const Bucket& b : buckets_) {
    const float* at = buffer_.data() + b.offset;
    const float* has = at + b.floats - int64_t(b.params.size());
    for (size_t i : b.params) {
      const int64_t n = params_[i].numel();
      if (*has++ > 0) {
        float* g = params_[i].GradBuffer().data();
        for (int64_t j = 0; j < n; ++j) g[j] = at[j] * scale;
      }
      at += n;
    }
  }
  timing_.seconds += Since(start);
  return timing_;
}

}  // namespace flowclas::train
