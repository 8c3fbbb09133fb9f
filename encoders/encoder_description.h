#ifndef FLOWCLAS_ENCODERS_ENCODER_DESCRIPTION_H_
#define FLOWCLAS_ENCODERS_ENCODER_DESCRIPTION_H_

// EncoderDescription: what a program needs to know to run a frozen ONNX backbone, read from a
// small JSON file committed beside the code (encoders/descriptions/*.json):
//
//   {
//     "name": "espnetv2_s2.0_cityscapes",
//     "model": "espnetv2_s2.0_cityscapes_feat.onnx",   // file name, resolved as described below
//     "input_multiple": 32,                              // H and W are padded up to multiples
//     "channel_order": "rgb",                            // or "bgr": order of the input planes
//     "scale": 0.00392156862745098,                      // x' = (x * scale - mean[c]) / std[c],
//     "mean": [0.485, 0.456, 0.406],                     //   x the 8-bit value, per plane
//     "std": [0.229, 0.224, 0.225],
//     "default_tap": "feat_s8",
//     "taps": {                                           // named graph outputs
//       "feat_s8":  {"channels": 256, "stride": 8},
//       "feat_s16": {"channels": 512, "stride": 16},
//       "tokens":   {"channels": 1024, "stride": 14, "layout": "tokens", "prefix_tokens": 5}
//     }
//   }
//
// A tap's "layout" is "nchw" (default: N x C x H' x W') or "tokens" (a ViT's N x T x C, whose
// first prefix_tokens entries — class and register tokens — are dropped and the rest reshaped
// to the H' x W' patch grid, row-major).
//
// The model file is looked for in order: an absolute "model"; model_dir when given; the JSON's
// own folder; $FLOWCLAS_SHARED_DIR/data/encoders; <project>/../shared/data/encoders.
//
//   const std::string dir = EncoderDescriptionDir();
//   EncoderDescription d = LoadEncoderDescription(dir + "/espnetv2_s2.0_cityscapes.json");
//   std::string onnx = ResolveModelPath(d, "");   // throws listing the places it looked

#include <map>
#include <string>
#include <vector>

namespace flowclas::encoders {

struct EncoderTap {
  int channels = 0;
  int stride = 0;
  bool tokens = false;    // layout "tokens"
  int prefix_tokens = 0;  // tokens to drop before the patch grid
};

struct EncoderDescription {
  std::string name;
  std::string model;
  std::string source_file;  // the JSON it came from ("" when built in code)
  int input_multiple = 32;
  bool bgr = false;
  double scale = 1.0 / 255.0;
  std::vector<double> mean = {0, 0, 0};
  std::vector<double> std = {1, 1, 1};
  std::string default_tap;
  std::map<std::string, EncoderTap> taps;
};

// Parses a description; throws naming the file on malformed JSON or missing / invalid fields.
EncoderDescription ParseEncoderDescription(const std::string& json_text,
                                           const std::string& source_file);
EncoderDescription LoadEncoderDescription(const std::string& path);

// The committed descriptions' folder: $FLOWCLAS_ENCODER_DIR when set; else encoders/descriptions of
// the source tree the library was built from, while it exists; else the installed copy
// (<prefix>/share/flowclas/encoders at the prefix the tree was configured with).
std::string EncoderDescriptionDir();

// The model file's path; throws naming the description and every place tried when absent.
std::string ResolveModelPath(const EncoderDescription& d, const std::string& model_dir);

}  // namespace flowclas::encoders

#endif  // FLOWCLAS_ENCODERS_ENCODER_DESCRIPTION_H_
