#include "data/train_loader.h"

#include <numeric>
#include <string>
#include <stdexcept>

#include "data/rng.h"

namespace flowclas::data {

TrainLoader::TrainLoader(std::shared_ptr<const Dataset> inliers,
                         std::shared_ptr<const OutlierBank> outliers,
                         std::shared_ptr<const encoders::Encoder> encoder,
                         const TrainLoaderOptions& options)
    : inliers_(std::move(inliers)),
      outliers_(std::move(outliers)),
      encoder_(std::move(encoder)),
      options_(options),
      mixer_(options.mix) {
  if (!inliers_ || !outliers_ || !encoder_)
    throw std::invalid_argument("TrainLoader: inliers, outliers and encoder are required");
  if (inliers_->size() <= 0 || outliers_->size() <= 0)
    throw std::invalid_argument("TrainLoader: empty inlier set or outlier bank");
  if (options.batch_size <= 0 || options.num_threads < 0 || options.prefetch < 1)
    throw std::invalid_argument("TrainLoader: batch_size > 0, num_threads >= 0, prefetch >= 1");
  if (options.start_step < 0) throw std::invalid_argument("TrainLoader: start_step must be >= 0");
  if (options.shards < 1 || options.shard < 0 || options.shard >= options.shards ||
      options.batch_size % options.shards != 0)
    throw std::invalid_argument("TrainLoader: batch " + std::to_string(options.batch_size) +
                                " cannot be split into " + std::to_string(options.shards) +
                                " equal parts (shard " + std::to_string(options.shard) + ")");
  next_to_make_ = next_to_give_ = options.start_step;
  // OpenCV creates the object behind MatExpr (cv::Mat::zeros, ones, eye) lazily, with a
  // double-checked lock over a plain pointer: two workers evaluating their first MatExpr at once
  // race on it (ThreadSanitizer reported it from the synthetic scenes). One evaluation here,
  // before any worker exists, initialises it for good.
  (void)cv::Mat(cv::Mat::zeros(1, 1, CV_8UC1));
  for (int i = 0; i < options.num_threads; ++i) workers_.emplace_back([this] { Work(); });
}

TrainLoader::~TrainLoader() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  for (std::thread& t : workers_) t.join();
}

int64_t TrainLoader::steps_per_epoch() const {
  return (inliers_->size() + options_.batch_size - 1) / options_.batch_size;
}

int64_t TrainLoader::InlierIndex(int64_t k) const {
  const int64_t n = inliers_->size();
  const int64_t epoch = k / n, pos = k % n;
  if (!options_.shuffle) return pos;
  // Fisher-Yates with the epoch's own generator; O(N) per call, negligible beside decoding.
  std::vector<int64_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::mt19937_64 rng(SampleSeed(options_.seed, static_cast<uint64_t>(epoch), 7));
  for (int64_t i = n - 1; i > 0; --i) std::swap(order[i], order[UniformInt(rng, 0, i)]);
  return order[pos];
}

MixResult TrainLoader::MakeSample(int64_t k) const {
  std::mt19937_64 rng(SampleSeed(options_.seed, static_cast<uint64_t>(k)));
  const int64_t outlier = UniformInt(rng, 0, outliers_->size() - 1);
  const Sample in = inliers_->Get(InlierIndex(k));
  const OutlierSample out = outliers_->Get(outlier);
  MixResult r = mixer_.Mix(in, out, rng);
  return r;
}

TrainBatch TrainLoader::MakeBatch(int64_t step) const {
  const int B = options_.batch_size / options_.shards;  // this shard's slots of the batch
  const int64_t first = step * options_.batch_size + int64_t(options_.shard) * B;
  TrainBatch b;
  b.step = step;
  std::vector<cv::Mat> images;  // B mix crops, then B outlier crops: one encoder call
  images.resize(2 * B);
  std::vector<cv::Mat> labels_mix(B), labels_out(B);
  for (int i = 0; i < B; ++i) {
    const int64_t k = first + i;
    MixResult r = MakeSample(k);
    images[i] = r.mix_image;
    images[B + i] = r.out_image;
    labels_mix[i] = r.mix_labels;
    labels_out[i] = r.out_labels;
    b.names.push_back(r.name);
  }
  const cv::Size crop = images[0].size();
  const encoders::Padding pad = encoders::PaddingToMultiple(crop, encoder_->input_multiple());
  const cv::Size ps = encoders::PaddedSize(crop, encoder_->input_multiple());
  b.content = pad.ContentRect(crop);
  const Tensor<float> f = encoder_->Encode(images);
  const int64_t per = f.numel() / (2 * B);
  const Shape fs{B, f.dim(1), f.dim(2), f.dim(3)};
  b.features_mix = Tensor<float>(fs);
  b.features_out = Tensor<float>(fs);
  std::copy(f.data(), f.data() + B * per, b.features_mix.data());
  std::copy(f.data() + B * per, f.data() + 2 * B * per, b.features_out.data());
  b.labels_mix = Tensor<uint8_t>(Shape{B, ps.height, ps.width});
  b.labels_out = Tensor<uint8_t>(Shape{B, ps.height, ps.width});
  const int64_t plane = int64_t(ps.height) * ps.width;
  for (int i = 0; i < B; ++i) {
    const cv::Mat ym = encoders::PadLabels(labels_mix[i], pad),
                  yo = encoders::PadLabels(labels_out[i], pad);
    for (int r = 0; r < ps.height; ++r) {
      std::copy(ym.ptr<uint8_t>(r), ym.ptr<uint8_t>(r) + ps.width,
                b.labels_mix.data() + i * plane + int64_t(r) * ps.width);
      std::copy(yo.ptr<uint8_t>(r), yo.ptr<uint8_t>(r) + ps.width,
                b.labels_out.data() + i * plane + int64_t(r) * ps.width);
    }
  }
  if (options_.keep_images) {
    b.images_mix.assign(images.begin(), images.begin() + B);
    b.images_out.assign(images.begin() + B, images.end());
  }
  return b;
}

void TrainLoader::Work() {
  for (;;) {
    int64_t step;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [&] { return stop_ || next_to_make_ < next_to_give_ + options_.prefetch; });
      if (stop_) return;
      step = next_to_make_++;
    }
    TrainBatch batch;
    std::exception_ptr error;
    try {
      batch = MakeBatch(step);
    } catch (...) {
      error = std::current_exception();
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (error)
        failed_[step] = error;
      else
        ready_[step] = std::move(batch);
    }
    cv_.notify_all();
  }
}

TrainBatch TrainLoader::Next() {
  if (workers_.empty()) return MakeBatch(next_to_give_++);
  std::unique_lock<std::mutex> lock(mutex_);
  const int64_t step = next_to_give_;
  cv_.wait(lock, [&] { return ready_.count(step) || failed_.count(step); });
  ++next_to_give_;
  cv_.notify_all();
  if (auto it = failed_.find(step); it != failed_.end()) {
    std::exception_ptr e = it->second;
    failed_.erase(it);
    std::rethrow_exception(e);
  }
  TrainBatch b = std::move(ready_[step]);
  ready_.erase(step);
  return b;
}

}  // namespace flowclas::data
