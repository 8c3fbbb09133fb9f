#ifndef FLOWCLAS_LAYERS_FLOW_REGISTRY_H_
#define FLOWCLAS_LAYERS_FLOW_REGISTRY_H_

// The flow-layer registry: every layer a flow spec (layers/flow_spec.h) may name.
//
// A layer type registers once, in its own .cc, with MakeFlowLayerType: its spec name, the name
// of its child in the model, a one-line summary, its options' field list (layers/
// layer_options.h: parsed, printed and documented from that one list), an optional check of the
// options and of the channel count, and a builder for float and double:
//
//   const FlowLayerType& InvConvType() {
//     static const FlowLayerType type = MakeFlowLayerType<InvConvOptions>(
//         {"invconv", "invconv", "Glow's invertible 1x1 convolution, LU-decomposed"},
//         [](auto& v, InvConvOptions& o) {},
//         [](const InvConvOptions&, int64_t channels) -> std::string { return ""; },
//         [](auto tag, const InvConvOptions&, const FlowLayerBuild& b) {
//           using T = typename decltype(tag)::type;
//           return std::make_unique<InvConv<T>>(b.channels, b.rng);
//         });
//     return type;
//   }
//
// and one line in FlowLayerTypes() (flow_registry.cc) lists it. The list is explicit rather than
// filled by static constructors: the project ships static libraries, from which a linker drops
// any object file nothing references, registrar and all.
//
// A layer's state (parameters and extra state such as a permutation) is saved and loaded by
// Module (layers/module.h), under the child name the flow gives it; the flow's spec, in the
// checkpoint's architecture, rebuilds the same children on load. Its ONNX mapping registers in
// export/flow_layer_export.h, since layers/ may use only graph/.

#include <cstdint>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <type_traits>
#include <vector>

#include "layers/flow_layer.h"
#include "layers/layer_options.h"

namespace flowclas {

// The value type a builder makes a layer of (std::type_identity before C++20).
template <typename T>
struct TypeTag {
  using type = T;
};

// What a builder gets besides its options.
struct FlowLayerBuild {
  int64_t channels;      // C of the layer's input
  int block;             // the layer's block index (layers/flow_spec.h)
  uint64_t seed;         // the flow's seed
  std::mt19937_64* rng;  // the flow's generator for initial weights, shared by its layers in order
};

struct FlowLayerNames {
  std::string name;        // in specs: "affine_coupling"
  std::string child_name;  // in the model: "<block>.coupling"
  std::string summary;     // one line for --help
};

class FlowLayerType {
 public:
  FlowLayerNames names;
  // The canonical options from those given (strict); throws FlowSpecError naming the layer.
  std::function<LayerOptionList(const LayerOptionList& given)> canonical;
  // "" when the layer takes `channels` input channels, else why not.
  std::function<std::string(const LayerOptionList& canonical, int64_t channels)> check_channels;
  // The options with defaults and what they mean, one per line (--help).
  std::function<std::string()> help;

  template <typename T>
  std::unique_ptr<FlowLayer<T>> Build(const LayerOptionList& canonical,
                                      const FlowLayerBuild& b) const {
    if constexpr (std::is_same_v<T, float>) {
      return build_float(canonical, b);
    } else {
      return build_double(canonical, b);
    }
  }

  std::function<std::unique_ptr<FlowLayer<float>>(const LayerOptionList&, const FlowLayerBuild&)>
      build_float;
  std::function<std::unique_ptr<FlowLayer<double>>(const LayerOptionList&, const FlowLayerBuild&)>
      build_double;
};

// Reads `given` into Options through `fields` (then the reader's Finish).
template <typename Options, typename Fields>
Options ReadLayerOptions(const LayerOptionList& given, const std::string& who, Fields fields) {
  Options o;
  LayerOptionReader r(given, who);
  fields(r, o);
  r.Finish();
  return o;
}

// fields(v, options): the field list. check(options, channels) -> "" or the reason the options
// or the channel count are refused, saying the count ("needs at least 2 channels, got 1"); a
// range check applies at parse time, with channels = 0.
// build(TypeTag<T>{}, options, FlowLayerBuild) -> std::unique_ptr<Layer<T>> (T: float, double).
template <typename Options, typename Fields, typename Check, typename Builder>
FlowLayerType MakeFlowLayerType(FlowLayerNames names, Fields fields, Check check, Builder build) {
  FlowLayerType t;
  const std::string who = names.name;
  t.names = std::move(names);
  t.canonical = [who, fields, check](const LayerOptionList& given) {
    Options o = ReadLayerOptions<Options>(given, who, fields);
    const std::string why = check(o, 0);
    if (!why.empty()) throw FlowSpecError(who + ": " + why);
    LayerOptionWriter w;
    fields(w, o);
    return w.options;
  };
  t.check_channels = [who, fields, check](const LayerOptionList& canonical, int64_t channels) {
    return check(ReadLayerOptions<Options>(canonical, who, fields), channels);
  };
  t.help = [fields] {
    Options o;
    LayerOptionDoc d;
    fields(d, o);
    return d.text;
  };
  t.build_float = [who, fields, build](const LayerOptionList& canonical, const FlowLayerBuild& b) {
    return std::unique_ptr<FlowLayer<float>>(
        build(TypeTag<float>{}, ReadLayerOptions<Options>(canonical, who, fields), b));
  };
  t.build_double = [who, fields, build](const LayerOptionList& canonical, const FlowLayerBuild& b) {
    return std::unique_ptr<FlowLayer<double>>(
        build(TypeTag<double>{}, ReadLayerOptions<Options>(canonical, who, fields), b));
  };
  return t;
}

// For a layer without options: MakeFlowLayerType<NoLayerOptions>(names, NoLayerFields, ...).
struct NoLayerOptions {};
inline constexpr auto NoLayerFields = [](auto&, NoLayerOptions&) {};
// For a layer that takes any options and any channel count.
inline constexpr auto AcceptAll = [](const auto&, int64_t) { return std::string(); };

// Every registered layer type, in --help order.
const std::vector<const FlowLayerType*>& FlowLayerTypes();
// The type registered as `name`; null when none is.
const FlowLayerType* FindFlowLayerType(const std::string& name);
// "actnorm, affine_coupling, ...": the registered names, for messages.
std::string FlowLayerTypeNames();

// The registered types (each defined in its layer's .cc).
const FlowLayerType& ActnormType();
const FlowLayerType& PermutationType();
const FlowLayerType& AffineCouplingType();
const FlowLayerType& AllInOneType();
const FlowLayerType& InvConvType();
const FlowLayerType& SplineCouplingType();

}  // namespace flowclas

#endif  // FLOWCLAS_LAYERS_FLOW_REGISTRY_H_
