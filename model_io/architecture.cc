#include "model_io/architecture.h"

namespace flowclas::model_io {

nlohmann::json ArchitectureJson(const FlowClasModelOptions& model) {
  return WriteStruct(model, [](auto& v, FlowClasModelOptions& m) { ArchitectureFields(v, m); });
}

FlowClasModelOptions ArchitectureFromJson(const nlohmann::json& json, const std::string& source) {
  return ReadStruct<FlowClasModelOptions>(
      json, source, [](auto& v, FlowClasModelOptions& m) { ArchitectureFields(v, m); });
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
