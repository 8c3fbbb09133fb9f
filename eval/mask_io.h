#ifndef FLOWCLAS_EVAL_MASK_IO_H_
#define FLOWCLAS_EVAL_MASK_IO_H_

// Reading class-agnostic masks (e.g. SAM 2 automatic masks exported by a Python script) for the
// score smoothing of mask_smoothing.h. Two layouts, one image each:
//
// 1. A folder of binary masks, one PNG per mask (8-bit gray, nonzero = inside):
//      masks/frame_0001/000.png, 001.png, ...
//    with the predicted IoUs, when known, in masks/frame_0001/masks.json
//      {"masks": [{"file": "000.png", "predicted_iou": 0.97}, {"file": "001.png", ...}]}
//    or masks/frame_0001/masks.csv
//      file,predicted_iou
//      000.png,0.97
//    With metadata, every PNG of the folder must be listed and every listed file must exist;
//    without, every *.png is read in file-name order with predicted IoU 1.0.
//
// 2. An instance-id map: one PNG (8- or 16-bit gray) where 0 is "no mask" and each id k > 0 is
//    one mask, with optional IoUs in a JSON beside it (same path, extension .json):
//      masks/frame_0001.png + masks/frame_0001.json
//      {"instances": [{"id": 1, "predicted_iou": 0.97}, {"id": 2, "predicted_iou": 0.91}]}
//    Every id in the map must be listed when the JSON exists; without it, IoU 1.0 in id order.
//
//   std::vector<ScoreMask> m = ReadMaskFolder("masks/frame_0001");
//   std::vector<ScoreMask> m = ReadInstanceMap("masks/frame_0001.png");
//
// Errors (std::runtime_error) start with the offending file's path: unreadable or not a PNG mask,
// bad metadata, a mask whose size differs from the others.

#include <string>
#include <vector>

#include "eval/mask_smoothing.h"

namespace flowclas::eval {

std::vector<ScoreMask> ReadMaskFolder(const std::string& dir);
std::vector<ScoreMask> ReadInstanceMap(const std::string& png_path);

// A directory -> ReadMaskFolder, a file -> ReadInstanceMap; throws when `path` does not exist.
std::vector<ScoreMask> ReadMasks(const std::string& path);

}  // namespace flowclas::eval

#endif  // FLOWCLAS_EVAL_MASK_IO_H_
