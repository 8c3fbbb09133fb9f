// Fuzz target: flow specs (layers/flow_spec.h, layers/named_flows.h ResolveFlowSpec), the text of
// --flow and of a checkpoint's architecture. A spec that reads must print a canonical text that
// reads back to itself, and a small one must build (4 channels, at most 32 layers: the builder's
// channel checks are part of the contract).

#include "layers/flow.h"
#include "layers/named_flows.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  flowclas::fuzz::ExpectOnlyRuntimeErrors([&] {
    const std::string text = flowclas::fuzz::Text(data, size);
    const std::string canonical = flowclas::FlowSpecText(flowclas::ResolveFlowSpec(text));
    if (flowclas::FlowSpecText(flowclas::ResolveFlowSpec(canonical)) != canonical) __builtin_trap();
    if (flowclas::FlattenFlowSpec(flowclas::ResolveFlowSpec(canonical)).size() <= 32) {
      const flowclas::Flow<float> flow(flowclas::FlowOptions{.channels = 4, .spec = canonical});
      if (flow.spec_text() != canonical) __builtin_trap();
    }
  });
  return 0;
}
