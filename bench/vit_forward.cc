// vit_forward: times the native DINOv2 ViT forward (encoders/dinov2_vit.h) on one input, for
// bench/compare_vit.py, which runs it alternately with bench/torch_vit.py on the same weights.
//
//   ./build/bench/vit_forward --model=vits14 --weights=/tmp/vits14.pth --height=518 --width=1036
//
// Prints one JSON line: the median forward time over --iters runs (after --warmup), the FLOP of
// one forward (the GEMMs: patch embedding, qkv, q k^T, attention x v, projection, MLP), and the
// process's peak RSS (weights + activations; inference keeps no tape). For bench/compare_ort.py,
// which runs the same weights under ONNX Runtime (bench/torch_vit_onnx.py, bench/ort_peer.js):
// --input_out writes the input (raw float32, C order), the file ort_peer.js reads, and
// --outputs_out=PREFIX the last forward's output as PREFIX.features.f32, the name of the
// exported graph's output.
#include <gflags/gflags.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "encoders/dinov2_vit.h"
#include "graph/ops/gemm.h"
#include "graph/parallel.h"

DEFINE_string(model, "vits14", "VitConfig preset (vits14, vitb14, vitl14, ..._reg)");
DEFINE_string(weights, "", "a DINOv2 state dict (.pth or .safetensors)");
DEFINE_string(rein, "", "optional Rein state dict (bare LoRAReins keys)");
DEFINE_int32(height, 518, "input height (multiple of 14)");
DEFINE_int32(width, 1036, "input width (multiple of 14)");
DEFINE_int32(batch, 1, "images per forward");
DEFINE_int32(threads, 2, "threads");
DEFINE_int32(warmup, 1, "untimed forwards first");
DEFINE_int32(iters, 3, "timed forwards");
DEFINE_string(tap, "last_block", "last_block | last_block_norm | block<l>");
DEFINE_string(input_out, "", "write the input here (raw float32)");
DEFINE_string(outputs_out, "", "write the output as PREFIX.features.f32 (raw float32)");

namespace {

void WriteRaw(const std::string& path, const flowclas::Tensor<float>& t) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(t.data()),
            static_cast<std::streamsize>(sizeof(float) * t.numel()));
  if (!out) throw std::runtime_error(path + ": could not write");
}

}  // namespace

int main(int argc, char** argv) {
  gflags::ParseCommandLineFlags(&argc, &argv, true);
  using namespace flowclas;
  SetNumThreads(FLAGS_threads);
  const encoders::VitConfig c = encoders::VitConfig::Preset(FLAGS_model);
  const auto t_load = std::chrono::steady_clock::now();
  encoders::Dinov2Vit<float> vit(c, TensorFile::Open(FLAGS_weights));
  if (!FLAGS_rein.empty()) vit.LoadRein(TensorFile::Open(FLAGS_rein));
  const double load_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_load).count();
  Tensor<float> x(Shape{FLAGS_batch, 3, FLAGS_height, FLAGS_width});
  // The same input as bench/torch_vit.py: sin(0.37 (y W + x) + 1.3 c + 0.7 b) * 1.5.
  for (int64_t b = 0; b < FLAGS_batch; ++b)
    for (int64_t ch = 0; ch < 3; ++ch)
      for (int64_t y = 0; y < FLAGS_height; ++y)
        for (int64_t xx = 0; xx < FLAGS_width; ++xx)
          x.at(b, ch, y, xx) = static_cast<float>(
              std::sin(0.37 * double(y * FLAGS_width + xx) + 1.3 * ch + 0.7 * b) * 1.5);
  if (!FLAGS_input_out.empty()) WriteRaw(FLAGS_input_out, x);
  const encoders::VitTap tap = encoders::VitTap::Parse(FLAGS_tap);
  double check = 0;
  std::vector<double> times;
  Tensor<float> f;
  for (int i = 0; i < FLAGS_warmup + FLAGS_iters; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    f = vit.Forward(x, tap);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (i >= FLAGS_warmup) times.push_back(s);
    check = f[0] + f[f.numel() - 1];
  }
  if (!FLAGS_outputs_out.empty()) WriteRaw(FLAGS_outputs_out + ".features.f32", f);
  std::sort(times.begin(), times.end());
  const double median = times.empty() ? 0 : times[times.size() / 2];
  const double n = 1 + c.registers + double(FLAGS_height / 14) * (FLAGS_width / 14);
  const double np = double(FLAGS_height / 14) * (FLAGS_width / 14), d = c.embed_dim,
               hid = c.mlp_hidden;
  const double flop =
      FLAGS_batch * (2 * np * 588 * d + c.depth * (2 * n * d * 3 * d + 4 * n * n * d +
                                                   2 * n * d * d + 4 * n * d * hid));
  rusage usage;
  getrusage(RUSAGE_SELF, &usage);
  std::printf(
      "{\"side\": \"ours\", \"model\": \"%s\", \"forward_s\": %.6f, \"min_s\": %.6f, \"load_s\": "
      "%.3f, \"gflop\": %.3f, \"peak_rss_mib\": %.1f, \"threads\": %d, \"gemm\": \"%s\", "
      "\"check\": %.6g}\n",
      FLAGS_model.c_str(), median, times.empty() ? 0 : times[0], load_s, flop * 1e-9,
      usage.ru_maxrss / 1024.0, NumThreads(), GemmBackendName(ActiveGemmBackend()), check);
  return 0;
}
