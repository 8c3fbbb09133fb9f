// The spline coupling has no ONNX mapping (OpenCV DNN 4.6's importer lacks the ops of its bin
// search): exporting a model with one is refused, naming the layer and saying why.
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "export/onnx_export.h"
#include "tests/error_of.h"

namespace flowclas::export_onnx {
namespace {

TEST(SplineExport, ScoringModelRefusesTheSplineCouplingByName) {
  const FlowClasModel<float> model({.flow = {.channels = 6, .spec = "actnorm, spline_coupling"},
                                    .projection_channels = 0,
                                    .num_classes = 0,
                                    .input_norm = InputNorm::kNone});
  const std::string m = testing::ErrorOf<std::invalid_argument>([&] {
    ScoringModel(model,
                 {.feature_height = 4, .feature_width = 8, .image_height = 32, .image_width = 64});
  });
  EXPECT_NE(m.find("flow layer 1 (spline_coupling) is not exportable"), std::string::npos) << m;
}

}  // namespace
}  // namespace flowclas::export_onnx
