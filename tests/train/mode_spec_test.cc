// The mode table: every mode has one row and one name, and the rows say what the paper's Table 5
// says each ablation trains (outliers, terms, heads), and the K+1 variant with L_con.
#include "train/mode_spec.h"

#include <gtest/gtest.h>

#include <set>
#include <string>

namespace flowclas::train {
namespace {

constexpr ObjectiveMode kAllModes[] = {ObjectiveMode::kBaseline,     ObjectiveMode::kSegmentation,
                                       ObjectiveMode::kBinarySegOE,  ObjectiveMode::kKPlus1SegOE,
                                       ObjectiveMode::kOutlierMinOE, ObjectiveMode::kCLOnly,
                                       ObjectiveMode::kFull,         ObjectiveMode::kKPlus1SegCL};

TEST(ModeSpec, EveryModeHasOneRowAndANameThatParsesBack) {
  std::set<std::string> names;
  for (ObjectiveMode m : kAllModes) {
    EXPECT_EQ(ParseEnum<ObjectiveMode>(NameOf(m)), m);
    names.insert(NameOf(m));
    EXPECT_NO_THROW(SpecOf(m));
  }
  EXPECT_EQ(names.size(), std::size(kAllModes));
  EXPECT_EQ(std::size(EnumNames<ObjectiveMode>::kTable), std::size(kAllModes));
  EXPECT_EQ(EnumNames<ObjectiveMode>::kTable[0].value, ObjectiveMode::kFull) << "the default first";
}

TEST(ModeSpec, UnknownNameListsTheValidOnes) {
  try {
    ParseEnum<ObjectiveMode>("fulll");
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()),
              "unknown value 'fulll' (valid: full, baseline, segmentation, binary_seg_oe, "
              "k_plus_1_seg_oe, outlier_min_oe, cl_only, k_plus_1_seg_cl)");
  }
}

TEST(ModeSpec, RowsAreThePapersTable5) {
  struct Row {
    ObjectiveMode mode;
    bool outliers, contrastive, outlier_min;
    int64_t head_classes;  // with K = 19
  };
  for (const Row& r : {Row{ObjectiveMode::kBaseline, false, false, false, 0},
                       Row{ObjectiveMode::kSegmentation, false, false, false, 19},
                       Row{ObjectiveMode::kBinarySegOE, true, false, false, 2},
                       Row{ObjectiveMode::kKPlus1SegOE, true, false, false, 20},
                       Row{ObjectiveMode::kOutlierMinOE, true, false, true, 0},
                       Row{ObjectiveMode::kCLOnly, true, true, false, 0},
                       Row{ObjectiveMode::kFull, true, true, false, 19},
                       Row{ObjectiveMode::kKPlus1SegCL, true, true, false, 20}}) {
    SCOPED_TRACE(NameOf(r.mode));
    const ModeSpec& s = SpecOf(r.mode);
    EXPECT_EQ(s.uses_outliers, r.outliers);
    EXPECT_EQ(s.terms.contrastive, r.contrastive);
    EXPECT_EQ(s.projection_head(), r.contrastive);
    EXPECT_EQ(s.terms.outlier_min, r.outlier_min);
    EXPECT_EQ(s.head_classes(19), r.head_classes);
    EXPECT_EQ(s.segmentation_head(), r.head_classes > 0);
    EXPECT_EQ(s.trains_heads(), r.contrastive || r.head_classes > 0);
  }
}

}  // namespace
}  // namespace flowclas::train
