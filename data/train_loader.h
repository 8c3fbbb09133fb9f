#ifndef FLOWCLAS_DATA_TRAIN_LOADER_H_
#define FLOWCLAS_DATA_TRAIN_LOADER_H_

// TrainLoader: assembles FlowCLAS training batches — (I_mix, y_mix, x_out, y_out) — and encodes
// them with the frozen encoder on worker threads while the model trains on the previous batch.
//
//   auto inliers = std::shared_ptr<Dataset>(OpenDataset("synthetic:train"));
//   auto outliers = std::shared_ptr<OutlierBank>(OpenOutlierBank("synthetic"));
//   auto encoder = std::shared_ptr<Encoder>(OpenEncoder("builtin"));
//   TrainLoaderOptions opt;
//   opt.batch_size = 4; opt.seed = 1; opt.mix.height = 256; opt.mix.width = 512;
//   TrainLoader loader(inliers, outliers, encoder, opt);
//   for (int step = 0; step < 1000; ++step) {
//     TrainBatch b = loader.Next();   // b.step == step
//     // b.features_mix, b.features_out: B x C x h x w (float)
//     // b.labels_mix, b.labels_out:     B x H x W (uint8), H = h * stride
//   }
//
// Sample k of the run (batch k / B, slot k % B) comes from a generator seeded with
// SampleSeed(seed, k): the inlier is position k % N of epoch k / N's shuffled order (the
// shuffle itself seeded from (seed, epoch)), the outlier is drawn uniformly from the bank with
// the sample's generator, then the copy-paste mixer uses the same generator. Nothing depends on
// which thread made a batch or when, so a run is reproducible for a seed whatever num_threads.
//
// Data parallelism: with shards = N, the loader of shard r makes only slots r B/N .. (r+1) B/N - 1
// of every batch (B = batch_size, the global batch; N must divide it), the same samples a single
// loader puts in those slots, so N loaders together make exactly the single loader's batches.
//
// Labels stay at image resolution (the model downsamples them to the feature grid): the mixed
// crop, padded like the image to the encoder's input multiple with 255. `content` is the crop's
// rectangle inside the padded size. An exception in a worker (an unreadable file, ...) is
// rethrown by the Next() that wanted its batch.

#include <condition_variable>
#include <cstdint>
#include <exception>
#include <map>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "data/copy_paste_mixer.h"
#include "data/dataset.h"
#include "data/outlier_bank.h"
#include "encoders/encoder.h"
#include "graph/tensor.h"

namespace flowclas::data {

struct TrainLoaderOptions {
  int batch_size = 4;
  uint64_t seed = 0;
  int num_threads = 1;  // worker threads; 0 = make each batch inside Next()
  int prefetch = 2;     // batches made ahead of the consumer
  bool shuffle = true;  // false: inlier k % N in order
  bool keep_images = false;  // also return the RGB crops (for pictures)
  int64_t start_step = 0;    // the first batch Next() returns (resuming a run at that step)
  CopyPasteOptions mix;      // training size, scale factors, flips, ALLO options
  int shard = 0;             // this loader's part of each batch (data parallelism, above)
  int shards = 1;
};

struct TrainBatch {
  int64_t step = 0;
  Tensor<float> features_mix;  // B x C x h x w
  Tensor<float> features_out;  // B x C x h x w
  Tensor<uint8_t> labels_mix;  // B x H x W: inlier ids, 254 pasted, 255 void / padding
  Tensor<uint8_t> labels_out;  // B x H x W: 254 object, 0 background, 255 padding / ignored
  cv::Rect content;            // the crop inside H x W
  std::vector<cv::Mat> images_mix, images_out;  // RGB crops, when keep_images
  std::vector<std::string> names;               // "inlier+outlier" per sample
};  // with shards > 1, B above is this shard's batch_size / shards

class TrainLoader {
 public:
  TrainLoader(std::shared_ptr<const Dataset> inliers, std::shared_ptr<const OutlierBank> outliers,
              std::shared_ptr<const encoders::Encoder> encoder, const TrainLoaderOptions& options);
  ~TrainLoader();
  TrainLoader(const TrainLoader&) = delete;
  TrainLoader& operator=(const TrainLoader&) = delete;

  // The next batch, in step order (blocks until it is ready).
  TrainBatch Next();

  // Sample k of the run, un-encoded (what batch k / B holds in slot k % B).
  MixResult MakeSample(int64_t k) const;
  // The inlier index sample k uses.
  int64_t InlierIndex(int64_t k) const;
  int64_t steps_per_epoch() const;

 private:
  TrainBatch MakeBatch(int64_t step) const;
  void Work();

  std::shared_ptr<const Dataset> inliers_;
  std::shared_ptr<const OutlierBank> outliers_;
  std::shared_ptr<const encoders::Encoder> encoder_;
  TrainLoaderOptions options_;
  CopyPasteMixer mixer_;

  std::mutex mutex_;
  std::condition_variable cv_;
  std::map<int64_t, TrainBatch> ready_;
  std::map<int64_t, std::exception_ptr> failed_;
  int64_t next_to_make_ = 0;
  int64_t next_to_give_ = 0;
  bool stop_ = false;
  std::vector<std::thread> workers_;
};

}  // namespace flowclas::data

#endif  // FLOWCLAS_DATA_TRAIN_LOADER_H_
