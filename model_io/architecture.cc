#include "model_io/architecture.h"

#include "layers/named_flows.h"

namespace flowclas::model_io {

nlohmann::json ArchitectureJson(const FlowClasModelOptions& model) {
  return WriteStruct(model, [](auto& v, FlowClasModelOptions& m) { ArchitectureFields(v, m); });
}

FlowClasModelOptions ArchitectureFromJson(const nlohmann::json& json, const std::string& source) {
  FlowClasModelOptions m = ReadStruct<FlowClasModelOptions>(
      json, source, [](auto& v, FlowClasModelOptions& m) { ArchitectureFields(v, m); });
  // The spec must read with this build's registry (a layer from another version is named here,
  // not when the model is built).
  if (!m.flow.spec.empty()) try {
      ResolveFlowSpec(m.flow.spec, {m.flow.blocks, m.flow.subnet, m.flow.coupling});
    } catch (const FlowSpecError& e) {
      throw ConfigError(source + ": flow: " + e.what());
    }
  return m;
}

FlowClasModelOptions ArchitectureFromCheckpoint(const Archive& checkpoint) {
  const std::string where = checkpoint.source() + ": config.model";
  try {
    return ArchitectureFromJson(nlohmann::json::parse(checkpoint.GetString("config.model")), where);
  } catch (const nlohmann::json::exception& e) {
    throw ArchiveError(where + ": unreadable model configuration: " + e.what());
  } catch (const ConfigError& e) {
    throw ArchiveError(e.what());
  }
}

}  // namespace flowclas::model_io
