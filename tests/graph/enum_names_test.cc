// Enum name tables: names and values map both ways, and an unknown name is an error that lists
// the valid ones in table order.
#include "graph/enum_names.h"

#include <gtest/gtest.h>

#include "graph/ops/affine_update.h"

namespace flowclas {
namespace {

TEST(EnumNames, MapNamesAndValuesBothWays) {
  EXPECT_STREQ(NameOf(SoftClampKind::kTanhScaled), "tanh_scaled");
  EXPECT_EQ(ParseEnum<SoftClampKind>("tanh"), SoftClampKind::kTanh);
  EXPECT_EQ(EnumNameList<SoftClampKind>(), "tanh, tanh_scaled");
}

TEST(EnumNames, UnknownNameListsTheValidOnes) {
  try {
    ParseEnum<SoftClampKind>("Tanh");
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "unknown value 'Tanh' (valid: tanh, tanh_scaled)");
  }
}

}  // namespace
}  // namespace flowclas
