// ParseSpec and SpecOptions: the KIND[,k=v...][:PATH] grammar of dataset, outlier-bank and encoder
// specs, and the strict hand-out of options by name.
#include "graph/spec_text.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

namespace flowclas {
namespace {

// The message of what f() throws ("" when it returns).
template <typename F>
std::string ErrorOf(const F& f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(ParseSpec, SplitsKindOptionsAndPath) {
  const ParsedSpec p = ParseSpec("camvid,split=val,map=cityscapes:/data/cam:vid");
  EXPECT_EQ(p.kind, "camvid");
  EXPECT_EQ(p.options.at("split"), "val");
  EXPECT_EQ(p.options.at("map"), "cityscapes");
  EXPECT_EQ(p.path, "/data/cam:vid");
  EXPECT_EQ(ParseSpec("synthetic").kind, "synthetic");
  EXPECT_TRUE(ParseSpec("synthetic").path.empty());
  EXPECT_THROW(ParseSpec(":x"), std::runtime_error);
  EXPECT_THROW(ParseSpec("a,novalue:x"), std::runtime_error);
  EXPECT_THROW(ParseSpec("a,:x"), std::runtime_error);
  EXPECT_THROW(ParseSpec("a,=v"), std::runtime_error);
}

TEST(ParseSpec, AValueMayHoldEqualsSigns) {
  EXPECT_EQ(ParseSpec("dinov2,tap=block=3:m:w").options.at("tap"), "block=3");
}

TEST(ParseSpec, ThePathRunsToTheEndUnlessItEndsAtItsFirstComma) {
  EXPECT_EQ(ParseSpec("folder:/data/a,b").path, "/data/a,b");
  const ParsedSpec p =
      ParseSpec("dinov2,heads=2:custom:/w.pth,rein=/r.pth,tap=block=0", SpecPathEnd::kFirstComma);
  EXPECT_EQ(p.kind, "dinov2");
  EXPECT_EQ(p.path, "custom:/w.pth");
  EXPECT_EQ(p.options.size(), 3u);
  EXPECT_EQ(p.options.at("heads"), "2");
  EXPECT_EQ(p.options.at("rein"), "/r.pth");
  EXPECT_EQ(p.options.at("tap"), "block=0");
  EXPECT_EQ(ParseSpec("onnx:/d.json", SpecPathEnd::kFirstComma).path, "/d.json");
  EXPECT_THROW(ParseSpec("onnx:/d.json,oops", SpecPathEnd::kFirstComma), std::runtime_error);
}

TEST(ParseSpec, AKeyGivenTwiceIsAnError) {
  EXPECT_NE(ErrorOf([] { ParseSpec("camvid,split=a,split=b:/x"); }).find("\"split\" given twice"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] {
              ParseSpec("d,tap=a:m:w,tap=b", SpecPathEnd::kFirstComma);
            }).find("\"tap\" given twice"),
            std::string::npos);
}

TEST(SpecOptions, HandsOptionsOutByNameWithDefaults) {
  const std::string spec = "synthetic,size=3,name=a,ratio=0.25:train";
  SpecOptions o(ParseSpec(spec), spec);
  EXPECT_TRUE(o.Has("size"));
  EXPECT_FALSE(o.Has("seed"));
  EXPECT_EQ(o.Int("size", 7), 3);
  EXPECT_FALSE(o.Has("size"));  // taken
  EXPECT_EQ(o.Int("seed", 7), 7);
  EXPECT_EQ(o.Str("name", "z"), "a");
  EXPECT_EQ(o.Str("other", "z"), "z");
  EXPECT_DOUBLE_EQ(o.Real("ratio", 1.0), 0.25);
  EXPECT_DOUBLE_EQ(o.Real("scale", 1.5), 1.5);
  EXPECT_NO_THROW(o.Done());
}

TEST(SpecOptions, IntAndRealRejectTrailingGarbage) {
  for (const char* value : {"3x", "3.5", " 3x", "x", "1e3"}) {
    const std::string spec = std::string("k,n=") + value;
    SpecOptions o(ParseSpec(spec), spec);
    const std::string e = ErrorOf([&] { o.Int("n", 0); });
    EXPECT_NE(e.find("option n=" + std::string(value) + " is not an integer"), std::string::npos)
        << e;
    EXPECT_NE(e.find("spec \"" + spec + "\""), std::string::npos) << e;
  }
  for (const char* value : {"0.5x", "1e", "x", "0.5 1"}) {
    const std::string spec = std::string("k,r=") + value;
    SpecOptions o(ParseSpec(spec), spec);
    const std::string e = ErrorOf([&] { o.Real("r", 0); });
    EXPECT_NE(e.find("option r=" + std::string(value) + " is not a number"), std::string::npos)
        << e;
  }
  const std::string spec = "k,n=-12,r=1e-3";
  SpecOptions o(ParseSpec(spec), spec);
  EXPECT_EQ(o.Int("n", 0), -12);
  EXPECT_DOUBLE_EQ(o.Real("r", 0), 1e-3);
}

TEST(SpecOptions, DoneNamesTheLeftoverOptionAndTheValidOnes) {
  const std::string spec = "synthetic,szie=3,seed=1:train";
  SpecOptions o(ParseSpec(spec), spec);
  o.Int("size", 0);
  o.Int("seed", 0);
  o.Int("height", 0);
  EXPECT_EQ(ErrorOf([&] { o.Done(); }),
            "spec \"synthetic,szie=3,seed=1:train\": unknown option \"szie\" (synthetic takes "
            "height, seed, size)");
  SpecOptions none(ParseSpec("builtin,tap=x"), "builtin,tap=x");
  EXPECT_EQ(ErrorOf([&] { none.Done(); }),
            "spec \"builtin,tap=x\": unknown option \"tap\" (builtin takes no options)");
  SpecOptions fine(ParseSpec("builtin"), "builtin");
  EXPECT_NO_THROW(fine.Done());
  EXPECT_EQ(ErrorOf([&] { fine.Fail("no path"); }), "spec \"builtin\": no path");
}

}  // namespace
}  // namespace flowclas
