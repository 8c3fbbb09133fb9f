#include "graph/tensor_file.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "tests/file_bytes.h"
#include "tests/graph/stored_zip.h"
#include "tests/json_fixtures.h"
#include "tests/temp_path.h"
#include "tests/test_data.h"

namespace flowclas {
namespace {

namespace fs = std::filesystem;
using namespace std::string_literals;
using testing::FixtureDir;
using testing::JsonFixture;
using testing::StoredZip;

std::string Vit(const std::string& name) { return FixtureDir() + "/vit/" + name; }

using testing::ReadBytes;

// A scratch file per test, removed at the end.
class TempFile {
 public:
  explicit TempFile(const std::string& bytes) {
    static int counter = 0;
    path_ = ::flowclas::testing::UniqueTempPath("tensor_file_" + std::to_string(counter++));
    std::ofstream(path_, std::ios::binary).write(bytes.data(), bytes.size());
  }
  ~TempFile() { fs::remove(path_); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

std::string Safetensors(const std::string& header, const std::string& data) {
  uint64_t n = header.size();
  return std::string(reinterpret_cast<char*>(&n), 8) + header + data;
}

// f() must throw TensorFileError whose message contains `part`.
template <typename F>
void ExpectFileError(F f, const std::string& part) {
  try {
    f();
    ADD_FAILURE() << "expected a TensorFileError containing \"" << part << "\"";
  } catch (const TensorFileError& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}

TEST(TensorFile, ReadsTorchSaveStateDict) {
  TensorFile f = TensorFile::Open(Vit("vit_a.pth"));
  EXPECT_STREQ(f.format(), "pth");
  EXPECT_TRUE(f.Has("blocks.1.mlp.fc2.weight"));
  EXPECT_EQ(f.Info("blocks.0.attn.qkv.weight").ShapeString(), "[96, 32]");
  EXPECT_EQ(f.Info("pos_embed").ShapeString(), "[1, 10, 32]");
  EXPECT_EQ(f.size(), 5u + 2u + 2u * 14u);  // + mask_token
}

TEST(TensorFile, PthAndHuggingFaceSafetensorsHoldTheSameWeights) {
  TensorFile pth = TensorFile::Open(Vit("vit_a.pth"));
  TensorFile st = TensorFile::Open(Vit("vit_a_hf.safetensors"));
  EXPECT_STREQ(st.format(), "safetensors");
  Tensor<float> qkv = pth.Get<float>("blocks.1.attn.qkv.weight");
  Tensor<float> k = st.Get<float>("encoder.layer.1.attention.attention.key.weight");
  ASSERT_EQ(k.shape(), Shape({32, 32}));
  for (int64_t i = 0; i < k.numel(); ++i) ASSERT_EQ(k[i], qkv[32 * 32 + i]);
  Tensor<double> cls = st.Get<double>("embeddings.cls_token");
  Tensor<double> cls2 = pth.Get<double>("cls_token");
  for (int64_t i = 0; i < cls.numel(); ++i) ASSERT_EQ(cls[i], cls2[i]);
}

TEST(TensorFile, ConvertsEveryDtypeAndStridedViews) {
  const auto& fx = JsonFixture("vit/vit_outputs.json");
  const std::vector<double> expected = fx["dtypes_expected"].get<std::vector<double>>();
  for (const std::string file : {"dtypes.pth", "dtypes.safetensors"}) {
    TensorFile f = TensorFile::Open(Vit(file));
    for (const std::string key : {"f32", "f16", "bf16", "f64"}) {
      Tensor<double> t = f.Get<double>(key, Shape{3, 11});
      for (int64_t i = 0; i < t.numel(); ++i) ASSERT_EQ(t[i], expected[i]) << file << " " << key;
    }
    EXPECT_STREQ(TensorDTypeName(f.Info("bf16").dtype), "BF16");
    Tensor<float> i64 = f.Get<float>("i64");
    for (int i = 0; i < 5; ++i) EXPECT_EQ(i64[i], i);
  }
  TensorFile f = TensorFile::Open(Vit("dtypes.pth"));
  const std::vector<double> view = fx["view_expected"].get<std::vector<double>>();
  Tensor<float> v = f.Get<float>("view", Shape{2, 3});
  for (int64_t i = 0; i < v.numel(); ++i) EXPECT_EQ(v[i], view[i]);
  Tensor<float> s = f.Get<float>("scalar", Shape{});
  EXPECT_EQ(s[0], 2.5f);
}

uint32_t Bits(float f) {
  uint32_t b;
  std::memcpy(&b, &f, 4);
  return b;
}

// Every F16 and BF16 value is a float, so widening is exact: subnormals, the largest finite values,
// signed zeros and infinities keep their values bit for bit, NaN stays NaN with its sign.
TEST(TensorFile, WidensHalfAndBFloat16Exactly) {
  const float inf = std::numeric_limits<float>::infinity();
  const std::vector<std::pair<uint16_t, float>> f16 = {
      {0x0001, std::ldexp(1.0f, -24)},     // the smallest subnormal
      {0x03ff, std::ldexp(1023.0f, -24)},  // the largest subnormal
      {0x0400, std::ldexp(1.0f, -14)},     // the smallest normal
      {0x7bff, 65504.0f},                  // the largest finite
      {0x3c00, 1.0f},
      {0x3555, 0.333251953125f},
      {0xc000, -2.0f},
      {0x8001, -std::ldexp(1.0f, -24)},
      {0x8000, -0.0f},
      {0x7c00, inf},
      {0xfc00, -inf}};
  const std::vector<std::pair<uint16_t, float>> bf16 = {
      {0x0001, std::ldexp(1.0f, -133)},    // the smallest subnormal
      {0x007f, std::ldexp(127.0f, -133)},  // the largest subnormal
      {0x0080, std::ldexp(1.0f, -126)},    // the smallest normal
      {0x7f7f, std::ldexp(255.0f, 120)},   // the largest finite
      {0x3f80, 1.0f},
      {0x4049, 3.140625f},
      {0xc000, -2.0f},
      {0x8001, -std::ldexp(1.0f, -133)},
      {0x8000, -0.0f},
      {0x7f80, inf},
      {0xff80, -inf}};
  // NaNs: quiet and signalling, of either sign.
  const std::vector<uint16_t> f16_nan = {0x7e00, 0x7c01, 0xfe00},
                              bf16_nan = {0x7fc0, 0x7f81, 0xffc0};
  auto file_of = [](const char* dtype, std::vector<uint16_t> bits) {
    const std::string data(reinterpret_cast<const char*>(bits.data()), 2 * bits.size());
    return Safetensors(std::string("{\"x\":{\"dtype\":\"") + dtype + "\",\"shape\":[" +
                           std::to_string(bits.size()) + "],\"data_offsets\":[0," +
                           std::to_string(data.size()) + "]}}",
                       data);
  };
  for (const auto& [dtype, values, nans] :
       {std::tuple{"F16", f16, f16_nan}, std::tuple{"BF16", bf16, bf16_nan}}) {
    std::vector<uint16_t> bits;
    for (const auto& [b, v] : values) bits.push_back(b);
    bits.insert(bits.end(), nans.begin(), nans.end());
    TempFile t(file_of(dtype, bits));
    TensorFile f = TensorFile::Open(t.path());
    const Tensor<float> x = f.Get<float>("x");
    const Tensor<double> xd = f.Get<double>("x");
    for (size_t i = 0; i < values.size(); ++i) {
      EXPECT_EQ(Bits(x[i]), Bits(values[i].second))
          << dtype << " 0x" << std::hex << values[i].first << std::dec << ": " << x[i];
      EXPECT_EQ(Bits(static_cast<float>(xd[i])), Bits(values[i].second)) << dtype << " " << i;
    }
    for (size_t k = 0; k < nans.size(); ++k) {
      const size_t i = values.size() + k;
      EXPECT_TRUE(std::isnan(x[i]) && std::isnan(xd[i])) << dtype << " " << i;
      EXPECT_EQ(std::signbit(x[i]), (nans[k] & 0x8000) != 0) << dtype << " " << i;
    }
  }
}

// torch.save's legacy serialization: a pickle of the magic number 0x1950a86a20f9469cfc6c (here
// as Python's pickle writes it with protocols 2 and 4), then more pickles and the storages. It is
// refused naming the format, the file and how to re-save it; other pickles are named as such.
TEST(TensorFile, NamesPyTorchsLegacySerialization) {
  const std::string magic = "\x8a\x0a\x6c\xfc\x9c\x46\xf9\x20\x6a\xa8\x50\x19."s;  // LONG1, STOP
  const std::string rest = "\x80\x02M\xe9\x03."s;  // the protocol version, 1001
  for (const std::string& head : {"\x80\x02"s, "\x80\x04\x95\x0d\x00\x00\x00\x00\x00\x00\x00"s}) {
    TempFile t(head + magic + rest);
    EXPECT_EQ(TorchSaveLayoutOf(t.path()), TorchSaveLayout::kLegacy);
    ExpectFileError([&] { TensorFile::Open(t.path()); },
                    t.path() +
                        ": PyTorch's legacy (pre-1.6) serialization (torch.save with "
                        "_use_new_zipfile_serialization=False), which is not read; re-save "
                        "it with a current PyTorch, which writes the zip format: "
                        "torch.save(torch.load(f), f2)");
  }
  TempFile pickle("\x80\x02}q\x00."s);  // a dict, pickled: not torch.save's
  EXPECT_EQ(TorchSaveLayoutOf(pickle.path()), TorchSaveLayout::kNone);
  ExpectFileError([&] { TensorFile::Open(pickle.path()); },
                  pickle.path() + ": a pickle stream that is not a torch.save file");
  EXPECT_EQ(TorchSaveLayoutOf(Vit("vit_a.pth")), TorchSaveLayout::kZip);
  EXPECT_EQ(TorchSaveLayoutOf(Vit("dtypes.safetensors")), TorchSaveLayout::kNone);
  EXPECT_EQ(TorchSaveLayoutOf(Vit("no_such_file.pth")), TorchSaveLayout::kNone);
}

TEST(TensorFile, ReadsAnMmsegCheckpointUnderRootAndPrefix) {
  TensorFileOptions o;
  o.root = "state_dict";
  o.prefix = "backbone.reins.";
  TensorFile f = TensorFile::Open(Vit("rein_a.pth"), o);
  EXPECT_EQ(f.size(), 11u);
  EXPECT_TRUE(f.Has("learnable_tokens_a"));
  EXPECT_FALSE(f.Has("decode_head.conv_seg.weight"));
  EXPECT_EQ(f.Info("scale").ShapeString(), "[]");
  // Without a root, nested dicts are flattened with dots.
  EXPECT_TRUE(TensorFile::Open(Vit("rein_a.pth")).Has("state_dict.backbone.reins.scale"));
  o.root = "model";
  ExpectFileError([&] { TensorFile::Open(Vit("rein_a.pth"), o); }, "no top-level entry \"model\"");
}

TEST(TensorFile, RefusesForeignGlobalsCompressionAndUnknownOpcodes) {
  ExpectFileError([] { TensorFile::Open(Vit("hostile_global.pth")); }, "global posix.system");
  ExpectFileError([] { TensorFile::Open(Vit("hostile_deflate.pth")); }, "compressed");
  ExpectFileError([] { TensorFile::Open(Vit("hostile_opcode.pth")); }, "opcode 0x49");
  // GLOBAL 'os system', STACK_GLOBAL 'builtins eval' crafted by hand.
  const std::string os_system = std::string("\x80\x02") + "cos\nsystem\nX\x02\x00\x00\x00ls\x85R."s;
  TempFile a(StoredZip({{"archive/data.pkl", os_system}}));
  ExpectFileError([&] { TensorFile::Open(a.path()); }, "global os.system is refused");
  const std::string eval = std::string("\x80\x04\x8c\x08") + "builtins" + "\x8c\x04" + "eval" +
                           "\x93" +
                           "X\x01\x00\x00\x00"s
                           "1\x85R.";
  TempFile b(StoredZip({{"archive/data.pkl", eval}}));
  ExpectFileError([&] { TensorFile::Open(b.path()); }, "global builtins.eval is refused");
  // With opaque globals the call becomes an inert placeholder (never run): no tensors, no error.
  TensorFileOptions o;
  o.opaque_globals = true;
  const std::string dict_eval =
      std::string("\x80\x02}X\x01\x00\x00\x00x"s) + "cos\nsystem\n" + "X\x02\x00\x00\x00ls\x85Rs."s;
  TempFile c(StoredZip({{"archive/data.pkl", dict_eval}}));
  EXPECT_EQ(TensorFile::Open(c.path(), o).size(), 0u);
  ExpectFileError([&] { TensorFile::Open(c.path()); }, "os.system");
}

// Found by the official_checkpoint fuzz target: a 53-byte file whose end record asks for zip64
// made the record's range check wrap around (n - 56 with n < 56) and read far outside the file.
TEST(TensorFile, RefusesAZip64RecordInAFileTooShortToHoldOne) {
  std::string bytes = "PK\x03\x04"s + std::string(4, '\0') + "PK\x06\x07"s + std::string(4, '\0') +
                      "I'"s + std::string(6, '\0') + "\x01"s + std::string(3, '\0');
  bytes += "PK\x05\x06"s + std::string(4, '\0') + "\xff\xff"s + std::string(6, '\xff') +
           std::string(7, '\0');
  ASSERT_LT(bytes.size(), 56u);
  TempFile t(bytes);
  EXPECT_THROW(TensorFile::Open(t.path()), TensorFileError);
}

TEST(TensorFile, RefusesTruncatedAndInconsistentZips) {
  const std::string good = ReadBytes(Vit("vit_a.pth"));
  for (size_t keep : {size_t{0}, size_t{10}, good.size() / 2, good.size() - 30, good.size() - 1}) {
    TempFile t(good.substr(0, keep));
    EXPECT_THROW(TensorFile::Open(t.path()), TensorFileError) << keep;
  }
  // A storage shorter than the tensor that uses it.
  const std::string pkl = std::string("\x80\x02}X\x01\x00\x00\x00w"s) +
                          "ctorch._utils\n_rebuild_tensor_v2\n(" +
                          "(X\x07\x00\x00\x00storagectorch\nFloatStorage\nX\x01\x00\x00\x00"s
                          "0X\x03\x00\x00\x00"s
                          "cpuK\x04t" +
                          "QK\x00K\x08\x85K\x01\x85\x89"s
                          "ctorch\nOrderedDict\n)Rtq\x00Rs."s;
  TempFile s(StoredZip({{"archive/data.pkl", pkl}, {"archive/data/0", std::string(16, '\0')}}));
  ExpectFileError([&] { TensorFile::Open(s.path()); }, "global torch.OrderedDict is refused");
  std::string fixed = pkl;
  fixed.replace(fixed.find("ctorch\nOrderedDict"), 18, "ccollections\nOrderedDict");
  TempFile s2(StoredZip({{"archive/data.pkl", fixed}, {"archive/data/0", std::string(16, '\0')}}));
  ExpectFileError([&] { TensorFile::Open(s2.path()); }, "reaches past its storage");
  TempFile s3(StoredZip({{"archive/data.pkl", fixed}}));
  ExpectFileError([&] { TensorFile::Open(s3.path()); }, "has no zip entry");
  std::string four = fixed;
  four.replace(four.find("K\x08\x85"), 3, "K\x04\x85");
  TempFile s4(StoredZip({{"archive/data.pkl", four}, {"archive/data/0", std::string(16, '\0')}}));
  EXPECT_EQ(TensorFile::Open(s4.path()).Info("w").ShapeString(), "[4]");
}

TEST(TensorFile, RefusesBadSafetensors) {
  TempFile short_file(std::string("\x05\x00\x00", 3));
  ExpectFileError([&] { TensorFile::Open(short_file.path()); }, "truncated safetensors");
  TempFile too_long(
      Safetensors("{}", "").replace(0, 8, std::string("\xff\x00\x00\x00\x00\x00\x00\x00", 8)));
  ExpectFileError([&] { TensorFile::Open(too_long.path()); }, "larger than the file");
  TempFile bad_json(Safetensors("{\"a\": [", ""));
  ExpectFileError([&] { TensorFile::Open(bad_json.path()); }, "not valid JSON");
  const std::string data(32, '\0');
  TempFile overlap(Safetensors(
      R"({"a":{"dtype":"F32","shape":[4],"data_offsets":[0,16]},"b":{"dtype":"F32","shape":[4],"data_offsets":[8,24]}})",
      data));
  ExpectFileError([&] { TensorFile::Open(overlap.path()); }, "overlap");
  TempFile range(Safetensors(R"({"a":{"dtype":"F32","shape":[16],"data_offsets":[0,64]}})", data));
  ExpectFileError([&] { TensorFile::Open(range.path()); }, "out of range");
  TempFile size(Safetensors(R"({"a":{"dtype":"F32","shape":[3],"data_offsets":[0,16]}})", data));
  ExpectFileError([&] { TensorFile::Open(size.path()); }, "16 bytes for shape [3]");
  TempFile dtype(
      Safetensors(R"({"a":{"dtype":"F8_E4M3","shape":[4],"data_offsets":[0,4]}})", data));
  ExpectFileError([&] { TensorFile::Open(dtype.path()); }, "dtype F8_E4M3");
  TempFile missing(Safetensors(R"({"a":{"dtype":"F32","shape":[4]}})", data));
  ExpectFileError([&] { TensorFile::Open(missing.path()); }, "lacks dtype, shape or data_offsets");
  ExpectFileError([] { TensorFile::Open(Vit("no_such_file.safetensors")); }, "cannot open");
}

TEST(TensorFile, GetChecksShapesAndNames) {
  TensorFile f = TensorFile::Open(Vit("vit_a.pth"));
  ExpectFileError([&] { f.Get<float>("norm.weight", Shape{31}); }, "shape [32], expected [31]");
  ExpectFileError([&] { f.Get<float>("norm.weightt"); }, "has no tensor \"norm.weightt\"");
}

// A PyTorch Lightning checkpoint (the FlowCLAS release's best_cityscapes.ckpt is one): the state
// dict sits under "state_dict" beside loops, callbacks, optimizer states (integer keys) and
// hyper-parameters that pickle a foreign class. Those are refused by default, and read as inert
// placeholders with opaque_globals.
TEST(TensorFile, ReadsALightningCheckpointsStateDict) {
  ExpectFileError(
      [] {
        TensorFile::Open(Vit("lightning_like.ckpt"), {"state_dict", "", false});
      },
      "global __main__.HyperParams is refused");
  TensorFile f = TensorFile::Open(Vit("lightning_like.ckpt"), {"state_dict", "model.", true});
  EXPECT_EQ(f.size(), 6u);
  EXPECT_EQ(f.Info("norms.0.weight").ShapeString(), "[8]");
  EXPECT_EQ(f.Info("flow_blocks.0.module_list.0.scale").ShapeString(), "[1, 8, 1, 1]");
  EXPECT_EQ(f.Info("flow_blocks.0.module_list.1.perm").dtype, TensorDType::kI64);
  Tensor<double> perm = f.Get<double>("flow_blocks.0.module_list.1.perm");
  std::vector<double> sorted(perm.data(), perm.data() + perm.numel());
  std::sort(sorted.begin(), sorted.end());
  for (int i = 0; i < 8; ++i) EXPECT_EQ(sorted[i], i);
  EXPECT_NEAR(f.Get<double>("base_dists.0.log_normalizer")[0], -4 * std::log(2 * M_PI), 1e-6);
}

TEST(StateDictReader, ListsMissingMismatchedAndUnexpectedKeys) {
  TensorFile f = TensorFile::Open(Vit("rein_a.pth"), {"state_dict", "backbone.reins.", false});
  StateDictReader r(f);
  r.Take<float>("scale", Shape{});
  r.Take<float>("mlp_token2feat.weight", Shape{32, 31});
  r.Take<float>("no_such_key", Shape{3});
  r.IgnorePrefix("transform.");
  try {
    r.Finish();
    ADD_FAILURE() << "expected an error";
  } catch (const TensorFileError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("missing keys: no_such_key"), std::string::npos) << m;
    EXPECT_NE(m.find("mlp_token2feat.weight [32, 32] (expected [32, 31])"), std::string::npos) << m;
    EXPECT_NE(m.find("unexpected keys: learnable_tokens_a"), std::string::npos) << m;
    EXPECT_EQ(m.find("transform.weight"), std::string::npos) << m;
  }
  StateDictReader ok(f);
  for (const std::string& n : f.Names()) ok.Ignore(n);
  EXPECT_NO_THROW(ok.Finish());
}

// Random corruption of real files and of the pickle alone: every outcome is a clean open (then
// every tensor converts) or a TensorFileError, never a crash or another exception.
TEST(TensorFile, SurvivesRandomCorruption) {
  std::mt19937 rng(7);
  const std::string pth = ReadBytes(Vit("rein_a.pth")), st = ReadBytes(Vit("dtypes.safetensors"));
  // The pickle of rein_a.pth, to mutate and re-zip with valid CRCs.
  const size_t header = pth.rfind(std::string("PK\x03\x04", 4), pth.find("data.pkl"));
  uint32_t pkl_size;
  uint16_t nlen, elen;
  // torch.save's local headers may leave the sizes to a data descriptor: take the central one.
  const size_t central = pth.rfind(std::string("PK\x01\x02", 4), pth.rfind("data.pkl"));
  std::memcpy(&pkl_size, pth.data() + central + 20, 4);
  std::memcpy(&nlen, pth.data() + header + 26, 2);
  std::memcpy(&elen, pth.data() + header + 28, 2);
  const size_t pkl_at = header + 30 + nlen + elen;
  const std::string pkl = pth.substr(pkl_at, pkl_size);
  ASSERT_EQ(pkl[0], '\x80');
  int opened = 0, refused = 0;
  for (int trial = 0; trial < 600; ++trial) {
    std::string bytes;
    const int kind = trial % 3;
    if (kind == 0) {
      bytes = pth;
    } else if (kind == 1) {
      bytes = st;
    } else {
      bytes = pkl;
    }
    const int flips = 1 + rng() % 4;
    for (int k = 0; k < flips; ++k) {
      const size_t at = kind == 0 ? bytes.size() - 1 - rng() % 400 : rng() % bytes.size();
      bytes[at] = static_cast<char>(rng());
    }
    if (rng() % 5 == 0) bytes.resize(rng() % bytes.size());
    if (kind == 2) bytes = StoredZip({{"x/data.pkl", bytes}});
    TempFile t(bytes);
    try {
      TensorFile f = TensorFile::Open(t.path(), {kind == 1 ? "" : "state_dict", "", true});
      for (const std::string& n : f.Names())
        if (f.Info(n).shape.size() <= 4) f.Get<float>(n);
      ++opened;
    } catch (const TensorFileError&) {
      ++refused;
    }
  }
  EXPECT_GT(refused, 50);
  EXPECT_GT(opened + refused, 599);
}

}  // namespace
}  // namespace flowclas
