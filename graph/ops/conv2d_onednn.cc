#include "graph/ops/conv2d_onednn.h"

#include <string>

#include "graph/ops/conv2d.h"

#ifdef FLOWCLAS_DNNL_PATH
#include <algorithm>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "graph/aligned_buffer.h"
#include "graph/ops/onednn.h"
#include "graph/parallel.h"
#endif

namespace flowclas {

#ifndef FLOWCLAS_DNNL_PATH
std::string OneDnnConv2dImplementation(ConvAlgorithm, bool, int64_t, int64_t, int64_t, int64_t,
                                       int64_t) {
  return "";
}
bool OneDnnConv2dForward(ConvAlgorithm, bool, const Tensor<float>&, const Tensor<float>&,
                         const Tensor<float>&, Tensor<float>*) {
  return false;
}
bool OneDnnConv2dWeightGrad(ConvAlgorithm, bool, const Tensor<float>&, const Tensor<float>&,
                            Tensor<float>*) {
  return false;
}
#else
namespace {

// ---- Tasks: (image, output channels [o0, o1)), from the shape alone (the header's rule) ----

constexpr int64_t kBlock = 16;  // the blocked layouts' channel block: halves split on it

struct Task {
  int64_t image, o0, o1;
};

std::vector<Task> MakeTasks(int64_t batch, int64_t c_out) {
  std::vector<Task> tasks;
  if (batch == 1 && c_out >= 2 * kBlock) {
    const int64_t half = (c_out / 2 + kBlock - 1) / kBlock * kBlock;
    return {{0, 0, half}, {0, half, c_out}};
  }
  for (int64_t b = 0; b < batch; ++b) tasks.push_back({b, 0, c_out});
  return tasks;
}

// ---- Primitives, created once per shape ----

enum class Kind { kForward, kWeightGrad };

// Everything a primitive depends on: c_out is the task's share of the c_out_total channels of
// the output (whose channel stride the plain layout needs).
struct Key {
  Kind kind;
  bool winograd, bias, bf16;
  int64_t c_in, c_out, c_out_total, k, height, width;
  auto Tie() const {
    return std::tie(kind, winograd, bias, bf16, c_in, c_out, c_out_total, k, height, width);
  }
  bool operator<(const Key& o) const { return Tie() < o.Tie(); }
};

// One primitive and the scratchpad it asks for.
struct Step {
  dnnl_primitive_t primitive = nullptr;
  dnnl_memory_desc_t scratchpad{};
  size_t scratch_bytes = 0;
};

// Forward: reorder in -> convolution -> reorder out, and the weights' reorder (done per call).
// Weight gradient: reorder x in, reorder g in -> backward-weights convolution -> reorder out.
struct Entry {
  bool ok = false;
  std::string implementation;                   // oneDNN's name of the convolution kernel
  Step conv, src_in, dst_in, dst_out, weights;  // dst_in: g for the weight gradient
  dnnl_memory_desc_t plain_src{}, plain_dst{}, plain_weights{}, plain_bias{};
  dnnl_memory_desc_t src{}, dst{}, weights_md{};  // the primitive's layouts
  size_t scratch_bytes = 0;                       // the largest step's
};

class Builder {
 public:
  explicit Builder(const OneDnn& d) : d_(d) {
    d_.dnnl_primitive_attr_create(&attr_);
    d_.dnnl_primitive_attr_set_scratchpad_mode(attr_, dnnl_scratchpad_mode_user);
  }
  ~Builder() { d_.dnnl_primitive_attr_destroy(attr_); }
  Builder(const Builder&) = delete;
  Builder& operator=(const Builder&) = delete;

  // A primitive descriptor for op (hint: the forward one, for a backward op), or nullptr.
  dnnl_primitive_desc_t Describe(const void* op, const_dnnl_primitive_desc_t hint) const {
    dnnl_primitive_desc_t pd = nullptr;
    if (d_.dnnl_primitive_desc_create(&pd, op, attr_, d_.engine, hint) != dnnl_success)
      return nullptr;
    return pd;
  }
  bool Make(const_dnnl_primitive_desc_t pd, Step* step) const {
    step->scratchpad = *d_.dnnl_primitive_desc_query_md(pd, dnnl_query_scratchpad_md, 0);
    step->scratch_bytes = d_.dnnl_memory_desc_get_size(&step->scratchpad);
    return d_.dnnl_primitive_create(&step->primitive, pd) == dnnl_success;
  }
  bool Reorder(const dnnl_memory_desc_t& from, const dnnl_memory_desc_t& to, Step* step) const {
    dnnl_primitive_desc_t pd = nullptr;
    if (d_.dnnl_reorder_primitive_desc_create(&pd, &from, d_.engine, &to, d_.engine, attr_) !=
        dnnl_success)
      return false;
    const bool made = Make(pd, step);
    d_.dnnl_primitive_desc_destroy(pd);
    return made;
  }
  dnnl_memory_desc_t Md(const dnnl_primitive_desc_t pd, dnnl_query_t what) const {
    return *d_.dnnl_primitive_desc_query_md(pd, what, 0);
  }

 private:
  const OneDnn& d_;
  dnnl_primitive_attr_t attr_ = nullptr;
};

dnnl_memory_desc_t Plain(const OneDnn& d, const dnnl_dims_t dims, const dnnl_dims_t strides) {
  dnnl_memory_desc_t md;
  d.dnnl_memory_desc_init_by_strides(&md, 4, dims, dnnl_f32, strides);
  return md;
}

dnnl_memory_desc_t Any(const OneDnn& d, const dnnl_dims_t dims, dnnl_data_type_t type) {
  dnnl_memory_desc_t md;
  d.dnnl_memory_desc_init_by_tag(&md, 4, dims, type, dnnl_format_tag_any);
  return md;
}

// Tries Winograd first when asked for it (k = 3, f32), then the direct kernel. In bf16 the
// products' inputs (x, w, and g for the weight gradient) are bf16 and what they produce is f32:
// the input reorders round to bf16 on the way into the blocked layout.
bool Build(const OneDnn& d, const Key& key, Entry* e) {
  const Builder b(d);
  const int64_t hw = key.height * key.width;
  const dnnl_dims_t src_dims{1, key.c_in, key.height, key.width};
  const dnnl_dims_t dst_dims{1, key.c_out, key.height, key.width};
  const dnnl_dims_t w_dims{key.c_out, key.c_in, key.k, key.k}, bias_dims{key.c_out};
  const dnnl_dims_t src_strides{key.c_in * hw, hw, key.width, 1};
  const dnnl_dims_t dst_strides{key.c_out_total * hw, hw, key.width, 1};
  e->plain_src = Plain(d, src_dims, src_strides);
  e->plain_dst = Plain(d, dst_dims, dst_strides);
  d.dnnl_memory_desc_init_by_tag(&e->plain_weights, 4, w_dims, dnnl_f32, dnnl_oihw);
  d.dnnl_memory_desc_init_by_tag(&e->plain_bias, 1, bias_dims, dnnl_f32, dnnl_a);
  const dnnl_data_type_t in = key.bf16 ? dnnl_bf16 : dnnl_f32;
  const dnnl_memory_desc_t src = Any(d, src_dims, in), w = Any(d, w_dims, in),
                           dst = Any(d, dst_dims, dnnl_f32), diff_dst = Any(d, dst_dims, in),
                           diff_w = Any(d, w_dims, dnnl_f32);
  const int64_t p = (key.k - 1) / 2;
  const dnnl_dims_t strides{1, 1}, pad_l{p, p}, pad_r{p, p};
  std::vector<dnnl_alg_kind_t> algorithms{dnnl_convolution_direct};
  if (key.winograd && key.k == 3 && !key.bf16)
    algorithms.insert(algorithms.begin(), dnnl_convolution_winograd);
  for (dnnl_alg_kind_t alg : algorithms) {
    dnnl_convolution_desc_t fwd;
    if (d.dnnl_convolution_forward_desc_init(&fwd, dnnl_forward_training, alg, &src, &w,
                                             key.bias ? &e->plain_bias : nullptr, &dst, strides,
                                             pad_l, pad_r) != dnnl_success)
      continue;
    dnnl_primitive_desc_t fpd = b.Describe(&fwd, nullptr);
    if (!fpd) continue;
    dnnl_primitive_desc_t pd = fpd;
    if (key.kind == Kind::kWeightGrad) {
      dnnl_convolution_desc_t bwd;
      pd = d.dnnl_convolution_backward_weights_desc_init(
               &bwd, alg, &src, &diff_w, nullptr, &diff_dst, strides, pad_l, pad_r) == dnnl_success
               ? b.Describe(&bwd, fpd)
               : nullptr;
    }
    bool ok = pd != nullptr;
    const char* name = nullptr;
    if (ok && d.dnnl_primitive_desc_query(pd, dnnl_query_impl_info_str, 0, &name) == dnnl_success)
      e->implementation = name;
    if (ok && key.kind == Kind::kForward) {
      e->src = b.Md(pd, dnnl_query_src_md);
      e->dst = b.Md(pd, dnnl_query_dst_md);
      e->weights_md = b.Md(pd, dnnl_query_weights_md);
      ok = b.Make(pd, &e->conv) && b.Reorder(e->plain_src, e->src, &e->src_in) &&
           b.Reorder(e->plain_weights, e->weights_md, &e->weights) &&
           b.Reorder(e->dst, e->plain_dst, &e->dst_out);
    } else if (ok) {
      e->src = b.Md(pd, dnnl_query_src_md);
      e->dst = b.Md(pd, dnnl_query_diff_dst_md);
      e->weights_md = b.Md(pd, dnnl_query_diff_weights_md);
      ok = b.Make(pd, &e->conv) && b.Reorder(e->plain_src, e->src, &e->src_in) &&
           b.Reorder(e->plain_dst, e->dst, &e->dst_in) &&
           b.Reorder(e->weights_md, e->plain_weights, &e->weights);
    }
    if (pd && pd != fpd) d.dnnl_primitive_desc_destroy(pd);
    d.dnnl_primitive_desc_destroy(fpd);
    if (!ok) continue;
    for (const Step* s : {&e->conv, &e->src_in, &e->dst_in, &e->dst_out, &e->weights})
      e->scratch_bytes = std::max(e->scratch_bytes, s->scratch_bytes);
    return true;
  }
  return false;
}

// The process's primitives. Entries are never removed, so the pointers stay valid.
const Entry& GetEntry(const OneDnn& d, const Key& key) {
  static std::mutex mutex;
  static std::map<Key, std::unique_ptr<Entry> > entries;
  const std::lock_guard<std::mutex> lock(mutex);
  std::unique_ptr<Entry>& e = entries[key];
  if (!e) {
    e = std::make_unique<Entry>();
    e->ok = Build(d, key, e.get());
  }
  return *e;
}

// ---- Running them ----

// Per-thread buffers that keep their capacity (a fresh multi-megabyte block per task would cost a
// page fault per 4 KiB); `Slot` tells apart the buffers one task needs at once.
enum Slot { kSrc, kDst, kWeights, kScratchpad };
template <Slot S>
void* Buffer(size_t bytes) {
  thread_local AlignedBuffer<float> buffer;
  const size_t floats = (bytes + sizeof(float) - 1) / sizeof(float);
  if (buffer.size() < floats) buffer.resize(floats);
  return buffer.data();
}

struct Arg {
  int arg;
  const dnnl_memory_desc_t* md;
  const void* data;
};

void Execute(const OneDnn& d, const Step& step, const std::vector<Arg>& args) {
  thread_local dnnl_stream_t stream = nullptr;
  if (!stream && d.dnnl_stream_create(&stream, d.engine, dnnl_stream_default_flags) != dnnl_success)
    throw std::runtime_error("Conv2d: cannot create a oneDNN stream");
  std::vector<dnnl_exec_arg_t> exec;
  exec.reserve(args.size() + 1);
  auto add = [&](int arg, const dnnl_memory_desc_t* md, const void* data) {
    dnnl_memory_t m = nullptr;
    if (d.dnnl_memory_create(&m, md, d.engine, const_cast<void*>(data)) != dnnl_success)
      throw std::runtime_error("Conv2d: cannot wrap a buffer as oneDNN memory");
    exec.push_back({arg, m});
  };
  for (const Arg& a : args) add(a.arg, a.md, a.data);
  if (step.scratch_bytes > 0)
    add(DNNL_ARG_SCRATCHPAD, &step.scratchpad, Buffer<kScratchpad>(step.scratch_bytes));
  const dnnl_status_t status =
      d.dnnl_primitive_execute(step.primitive, stream, static_cast<int>(exec.size()), exec.data());
  if (status == dnnl_success) d.dnnl_stream_wait(stream);
  for (const dnnl_exec_arg_t& a : exec) d.dnnl_memory_destroy(a.memory);
  if (status != dnnl_success)
    throw std::runtime_error("Conv2d: a oneDNN primitive failed (status " +
                             std::to_string(static_cast<int>(status)) + ")");
}

struct Problem {
  int64_t batch, c_in, c_out, k, height, width;
  bool bias, winograd, bf16;
  Key KeyOf(Kind kind, const Task& t) const {
    return {kind, winograd, bias, bf16, c_in, t.o1 - t.o0, c_out, k, height, width};
  }
  // Where task t's plane of a C-channel map starts: image t.image, channel `channel`.
  int64_t Offset(const Task& t, int64_t channels, int64_t channel) const {
    return (t.image * channels + channel) * height * width;
  }
};

// The entry of every task, or an empty vector when some shape has no primitive.
std::vector<const Entry*> Entries(const OneDnn& d, const Problem& pr, Kind kind,
                                  const std::vector<Task>& tasks) {
  std::vector<const Entry*> entries;
  for (const Task& t : tasks) {
    const Entry& e = GetEntry(d, pr.KeyOf(kind, t));
    if (!e.ok) return {};
    entries.push_back(&e);
  }
  return entries;
}

// Runs task(i, entry) for every task over ParallelFor, each thread single-threaded in oneDNN and
// with asynchronous signals held back for its whole chunk (onednn.h).
template <typename F>
void ForEachTask(const OneDnn& d, const std::vector<const Entry*>& entries, const F& task) {
  ParallelFor(
      static_cast<int64_t>(entries.size()),
      [&](int64_t t0, int64_t t1) {
        SingleThreadedOneDnn(d);
        const ScopedAsyncSignalsBlocked no_signal_frame_on_the_heap;
        for (int64_t i = t0; i < t1; ++i) task(i, *entries[i]);
      },
      1);
}

// Task t's image of x, reordered into the entry's layout; returns the buffer.
void* InputImage(const OneDnn& d, const Problem& pr, const Entry& e, const Task& t,
                 const Tensor<float>& x) {
  void* src = Buffer<kSrc>(d.dnnl_memory_desc_get_size(&e.src));
  Execute(d, e.src_in,
          {{DNNL_ARG_FROM, &e.plain_src, x.data() + pr.Offset(t, pr.c_in, 0)},
           {DNNL_ARG_TO, &e.src, src}});
  return src;
}

}  // namespace

std::string OneDnnConv2dImplementation(ConvAlgorithm algorithm, bool bf16, int64_t c_in,
                                       int64_t c_out, int64_t k, int64_t height, int64_t width) {
  const OneDnn* d = LoadedOneDnn();
  if (!d) return "";
  SingleThreadedOneDnn(*d);
  const Problem pr{2,   c_in, c_out, k, height, width, false, algorithm == ConvAlgorithm::kWinograd,
                   bf16};
  const Entry& e = GetEntry(*d, pr.KeyOf(Kind::kForward, Task{0, 0, c_out}));
  return e.ok ? e.implementation : "";
}

bool OneDnnConv2dForward(ConvAlgorithm algorithm, bool bf16, const Tensor<float>& x,
                         const Tensor<float>& w, const Tensor<float>& bias, Tensor<float>* y) {
  const OneDnn* d = LoadedOneDnn();
  if (!d) return false;
  SingleThreadedOneDnn(*d);  // before any primitive is created on this thread
  const Problem pr{x.dim(0), x.dim(1), w.dim(0),       w.dim(2),
                   x.dim(2), x.dim(3), bias.defined(), algorithm == ConvAlgorithm::kWinograd,
                   bf16};
  const std::vector<Task> tasks = MakeTasks(pr.batch, pr.c_out);
  const std::vector<const Entry*> entries = Entries(*d, pr, Kind::kForward, tasks);
  if (entries.empty()) return false;
  // Each distinct share of the weights (output channels [o0, o1)) in its primitive's layout, once
  // per call: one for whole images, two for the halves of one image.
  const int64_t per_output = pr.c_in * pr.k * pr.k;
  std::vector<std::pair<int64_t, AlignedBuffer<float> > > weights;  // by o0
  {
    const ScopedAsyncSignalsBlocked no_signal_frame_on_the_heap;  // onednn.h
    for (size_t i = 0; i < tasks.size(); ++i) {
      const int64_t o0 = tasks[i].o0;
      if (std::any_of(weights.begin(), weights.end(), [&](const auto& p) { return p.first == o0; }))
        continue;
      const Entry& e = *entries[i];
      weights.emplace_back(
          o0, AlignedBuffer<float>((d->dnnl_memory_desc_get_size(&e.weights_md) + 3) / 4));
      Execute(*d, e.weights,
              {{DNNL_ARG_FROM, &e.plain_weights, w.data() + o0 * per_output},
               {DNNL_ARG_TO, &e.weights_md, weights.back().second.data()}});
    }
  }
  auto weights_of = [&](int64_t o0) {
    for (const auto& p : weights)
      if (p.first == o0) return p.second.data();
    return static_cast<const float*>(nullptr);
  };
  ForEachTask(*d, entries, [&](int64_t i, const Entry& e) {
    const Task& t = tasks[i];
    void* src = InputImage(*d, pr, e, t, x);
    void* dst = Buffer<kDst>(d->dnnl_memory_desc_get_size(&e.dst));
    std::vector<Arg> args{{DNNL_ARG_SRC, &e.src, src},
                          {DNNL_ARG_WEIGHTS, &e.weights_md, weights_of(t.o0)},
                          {DNNL_ARG_DST, &e.dst, dst}};
    if (pr.bias) args.push_back({DNNL_ARG_BIAS, &e.plain_bias, bias.data() + t.o0});
    Execute(*d, e.conv, args);
    Execute(*d, e.dst_out,
            {{DNNL_ARG_FROM, &e.dst, dst},
             {DNNL_ARG_TO, &e.plain_dst, y->data() + pr.Offset(t, pr.c_out, t.o0)}});
  });
  return true;
}

bool OneDnnConv2dWeightGrad(ConvAlgorithm algorithm, bool bf16, const Tensor<float>& x,
                            const Tensor<float>& g, Tensor<float>* g_w) {
  const OneDnn* d = LoadedOneDnn();
  if (!d) return false;
  SingleThreadedOneDnn(*d);
  const Problem pr{x.dim(0), x.dim(1), g_w->dim(0), g_w->dim(2),
                   x.dim(2), x.dim(3), false,       algorithm == ConvAlgorithm::kWinograd,
                   bf16};
  const std::vector<Task> tasks = MakeTasks(pr.batch, pr.c_out);
  const std::vector<const Entry*> entries = Entries(*d, pr, Kind::kWeightGrad, tasks);
  if (entries.empty()) return false;
  // Image 0's tasks write their output channels' rows of g_w; every other image (whole-image
  // tasks) a partial sum of its own, added in image order afterwards.
  const int64_t size = g_w->numel(), per_output = pr.c_in * pr.k * pr.k;
  thread_local AlignedBuffer<float> partials;
  if (static_cast<int64_t>(partials.size()) < (pr.batch - 1) * size)
    partials.resize((pr.batch - 1) * size);
  float* partial = partials.data();  // the caller's thread_local, captured by pointer
  ForEachTask(*d, entries, [&](int64_t i, const Entry& e) {
    const Task& t = tasks[i];
    void* src = InputImage(*d, pr, e, t, x);
    void* diff_dst = Buffer<kDst>(d->dnnl_memory_desc_get_size(&e.dst));
    void* diff_w = Buffer<kWeights>(d->dnnl_memory_desc_get_size(&e.weights_md));
    Execute(*d, e.dst_in,
            {{DNNL_ARG_FROM, &e.plain_dst, g.data() + pr.Offset(t, pr.c_out, t.o0)},
             {DNNL_ARG_TO, &e.dst, diff_dst}});
    Execute(*d, e.conv,
            {{DNNL_ARG_SRC, &e.src, src},
             {DNNL_ARG_DIFF_DST, &e.dst, diff_dst},
             {DNNL_ARG_DIFF_WEIGHTS, &e.weights_md, diff_w}});
    float* out = (t.image == 0 ? g_w->data() : partial + (t.image - 1) * size) + t.o0 * per_output;
    Execute(*d, e.weights,
            {{DNNL_ARG_FROM, &e.weights_md, diff_w}, {DNNL_ARG_TO, &e.plain_weights, out}});
  });
  float* pw = g_w->data();
  for (int64_t b = 1; b < pr.batch; ++b) {
    const float* part = partial + (b - 1) * size;
    for (int64_t i = 0; i < size; ++i) pw[i] += part[i];
  }
  return true;
}
#endif  // FLOWCLAS_DNNL_PATH

}  // namespace flowclas
