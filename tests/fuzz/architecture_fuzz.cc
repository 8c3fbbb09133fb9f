// Fuzz target: a checkpoint's architecture (model_io/architecture.h ArchitectureFromJson), the
// JSON under "config.model" with its flow spec. What reads must write back to the same JSON.

#include <nlohmann/json.hpp>

#include "model_io/architecture.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const nlohmann::json json =
      nlohmann::json::parse(flowclas::fuzz::Text(data, size), nullptr, /*allow_exceptions=*/false);
  if (json.is_discarded()) return 0;
  flowclas::fuzz::ExpectOnlyRuntimeErrors([&] {
    const flowclas::FlowClasModelOptions m =
        flowclas::model_io::ArchitectureFromJson(json, "fuzz.json");
    const nlohmann::json written = flowclas::model_io::ArchitectureJson(m);
    if (flowclas::model_io::ArchitectureJson(
            flowclas::model_io::ArchitectureFromJson(written, "written")) != written)
      __builtin_trap();
  });
  return 0;
}
