// Flow specs (layers/flow_spec.h), the registry (layers/flow_registry.h) and the named flows
// (layers/named_flows.h): the canonical text round-trips, the official flow built from its spec is
// the very model FlowOptions always built, and every bad spec is one line naming its token.
#include <gtest/gtest.h>

#include <functional>

#include "layers/flow.h"
#include "layers/flow_registry.h"
#include "layers/named_flows.h"

namespace flowclas {
namespace {

// f() throws FlowSpecError whose one-line message holds every one of `parts`.
void ExpectThrowsWith(const std::function<void()>& f, const std::vector<std::string>& parts) {
  try {
    f();
    ADD_FAILURE() << "expected a FlowSpecError";
  } catch (const FlowSpecError& e) {
    const std::string msg = e.what();
    for (const std::string& p : parts) EXPECT_NE(msg.find(p), std::string::npos) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  }
}

std::string Canonical(const std::string& text, const NamedFlowDefaults& d = {}) {
  return FlowSpecText(ResolveFlowSpec(text, d));
}

TEST(FlowSpec, TheOfficialFlowsCanonicalText) {
  EXPECT_EQ(Canonical("official"),
            "16x[actnorm, permute, affine_coupling(subnet=residual, clamp=2, clamp_kind=tanh)]");
  EXPECT_EQ(FlowSpecText(OfficialFlowSpec({.blocks = 8, .subnet = SubnetKind::kSimple})),
            "8x[actnorm, permute, affine_coupling(subnet=simple, clamp=2, clamp_kind=tanh)]");
}

TEST(FlowSpec, CanonicalTextRoundTrips) {
  for (const char* text : {
           "actnorm",
           "  2 x [ actnorm ,permute,affine_coupling( clamp = 1.5 ) ] , actnorm",
           "3x[affine_coupling(clamp_kind=tanh_scaled, subnet=simple, clamp=0.1)]",
           "actnorm, 1x[permute], affine_coupling()",
           "official(blocks=3, clamp=2.5)",
       }) {
    SCOPED_TRACE(text);
    const std::string canonical = Canonical(text);
    // Parsing the canonical text and printing it again gives the same text, and every option is
    // written out.
    EXPECT_EQ(Canonical(canonical), canonical);
    EXPECT_EQ(FlowSpecText(ParseFlowSpecText(canonical)), canonical);
    if (canonical.find("affine_coupling") != std::string::npos)
      EXPECT_NE(canonical.find("clamp_kind="), std::string::npos);
  }
  EXPECT_EQ(Canonical("  2 x [ actnorm ,permute,affine_coupling( clamp = 1.5 ) ] , actnorm"),
            "2x[actnorm, permute, affine_coupling(subnet=residual, clamp=1.5, clamp_kind=tanh)], "
            "actnorm");
}

TEST(FlowSpec, RealOptionsPrintTheShortestTextThatReadsBack) {
  for (double v : {0.1, 1e-3, 2.0, 1.0 / 3, 12345.678, 5e-324}) {
    double back;
    ASSERT_TRUE(ParseOptionText(OptionText(v), &back)) << OptionText(v);
    EXPECT_EQ(back, v);
  }
  EXPECT_EQ(OptionText(2.0), "2");
  EXPECT_EQ(OptionText(0.1), "0.1");
}

TEST(FlowSpec, NamedFlowsTakeTheirDefaultsFromTheFlags) {
  const NamedFlowDefaults d{.blocks = 3, .subnet = SubnetKind::kSimple, .coupling = {.clamp = 1}};
  EXPECT_EQ(Canonical("official", d),
            "3x[actnorm, permute, affine_coupling(subnet=simple, clamp=1, clamp_kind=tanh)]");
  // An option of the name stands over the flag's value.
  EXPECT_EQ(Canonical("official(blocks=2)", d),
            "2x[actnorm, permute, affine_coupling(subnet=simple, clamp=1, clamp_kind=tanh)]");
  ASSERT_NE(FindNamedFlow("glow(blocks=2)"), nullptr);
  EXPECT_TRUE(FindNamedFlow("glow")->takes_defaults);
  EXPECT_FALSE(FindNamedFlow("fastflow")->takes_defaults);
  EXPECT_EQ(FindNamedFlow("2x[actnorm]"), nullptr);
  EXPECT_EQ(FindNamedFlow("actnorm"), nullptr);
}

TEST(FlowSpec, EveryRegisteredLayerHasHelpAndTakesItsOwnCanonicalOptions) {
  ASSERT_FALSE(FlowLayerTypes().empty());
  for (const FlowLayerType* t : FlowLayerTypes()) {
    SCOPED_TRACE(t->names.name);
    EXPECT_EQ(FindFlowLayerType(t->names.name), t);
    EXPECT_FALSE(t->names.summary.empty());
    const LayerOptionList defaults = t->canonical({});
    EXPECT_EQ(t->canonical(defaults), defaults);
    // Each option is documented with its default.
    for (const auto& [key, value] : defaults)
      EXPECT_NE(t->help().find(key + "=" + value), std::string::npos) << t->help();
    EXPECT_NE(FlowSpecHelp().find("  " + t->names.name + ": "), std::string::npos);
  }
}

// The official flow from its spec is the model FlowOptions always built: the same children
// (names), the same permutations and the same initial weights, bit for bit.
TEST(FlowSpec, TheOfficialSpecBuildsTheDefaultFlowBitForBit) {
  const FlowOptions defaults{.channels = 6, .blocks = 3, .seed = 11};
  FlowOptions from_spec = defaults;
  from_spec.spec = "3x[actnorm, permute, affine_coupling]";
  const Flow<double> a(defaults), b(from_spec);
  ASSERT_EQ(a.ParameterNames(), b.ParameterNames());
  EXPECT_EQ(a.ParameterNames()[0], "0.actnorm.b");
  const std::vector<Var<double>> pa = a.Parameters(), pb = b.Parameters();
  for (size_t i = 0; i < pa.size(); ++i)
    for (int64_t k = 0; k < pa[i].value().numel(); ++k)
      ASSERT_EQ(pa[i].value()[k], pb[i].value()[k]) << a.ParameterNames()[i];
  Archive sa, sb;
  a.Save(&sa);
  b.Save(&sb);
  EXPECT_EQ(sa.GetInts("2.permute.perm"), sb.GetInts("2.permute.perm"));
  EXPECT_EQ(a.spec_text(), b.spec_text());
  EXPECT_EQ(a.layer_type(2), "affine_coupling");
}

TEST(FlowSpec, BlocksNameTheLayersAndASecondLayerOfATypeInABlockIsNumbered) {
  const Flow<double> flow(
      FlowOptions{.channels = 4, .spec = "actnorm, 2x[actnorm, actnorm, permute]"});
  ASSERT_EQ(flow.num_layers(), 7u);
  EXPECT_EQ(
      flow.ParameterNames(),
      (std::vector<std::string>{"0.actnorm.b", "0.actnorm.log_s", "1.actnorm.b", "1.actnorm.log_s",
                                "1.actnorm2.b", "1.actnorm2.log_s", "2.actnorm.b",
                                "2.actnorm.log_s", "2.actnorm2.b", "2.actnorm2.log_s"}));
}

TEST(FlowSpec, BadSpecsAreOneLineNamingTheTokenAndWhatIsValid) {
  const auto expect = [](const std::string& text, const std::vector<std::string>& parts) {
    SCOPED_TRACE(text);
    ExpectThrowsWith([&] { ResolveFlowSpec(text); }, parts);
  };
  expect("", {"an empty flow"});
  expect("   ", {"an empty flow"});
  expect("2x[actnorm, permte]", {"column 13", "\"permte\"", "unknown layer", "actnorm, ", "permute",
                                 "named flows", "glow"});
  expect("affine_coupling(clamp=-1)", {"affine_coupling", "clamp", "must be > 0"});
  expect("affine_coupling(clmp=1)", {"unknown option \"clmp\"", "clamp, clamp_kind", "subnet"});
  expect("affine_coupling(clamp=two)", {"clamp", "expected a number", "'two'"});
  expect("affine_coupling(subnet=deep)", {"subnet", "unknown value 'deep'", "residual, simple"});
  expect("affine_coupling(clamp=)", {"a value for option \"clamp\""});
  expect("affine_coupling(clamp=1, clamp=2)", {"\"clamp\" given twice"});
  expect("actnorm(eps=1)", {"unknown option \"eps\"", "actnorm takes no options"});
  expect("0x[actnorm]", {"column 1", "a repeat count from 1"});
  expect("99999x[actnorm]", {"a repeat count from 1"});
  expect("2x[actnorm", {"(the end)", "',' or ']'"});
  expect("2x[]", {"expected a layer name"});
  expect("2[actnorm]", {"'x' after the repeat count"});
  expect("actnorm permute", {"column 9", "',' between layers"});
  expect("official(blocks=0)", {"official", "blocks", "must be from 1 to 4096"});
  // Sizes refused before anything is allocated (fuzz findings, tests/fuzz/corpus/flow_spec).
  expect("fastflow(steps=33000000000000)", {"steps", "must be from 1 to 4096"});
  expect("glow(blocks=5000)", {"blocks", "must be from 1 to 4096"});
  expect("4000x[actnorm, permute]", {"8000 layers", "at most 4096"});
  expect("glow(depth=3)", {"unknown option \"depth\"", "blocks, subnet, clamp, clamp_kind"});
}

TEST(FlowSpec, ALayerThatCannotTakeTheChannelCountIsRefusedNamingIt) {
  ExpectThrowsWith(
      [] { Flow<float>(FlowOptions{.channels = 1, .spec = "actnorm, affine_coupling"}); },
      {"column 10", "affine_coupling", "at least 2 channels", "got 1"});
}

}  // namespace
}  // namespace flowclas
