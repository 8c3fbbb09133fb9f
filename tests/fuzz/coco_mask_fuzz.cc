// Fuzz target: COCO masks (data/coco_mask.h). The first byte picks the reader, the next two the
// mask size (1..64 x 1..64), the rest is the payload:
//   even: a compressed RLE string -> ParseRleString -> DecodeRle (and EncodeRleString must
//         round-trip whatever parsed);
//   odd:  polygons as little-endian int16 coordinates in 1/4 px, a zero pair ending each one ->
//         RasterizePolygons.

#include <cstring>
#include <vector>

#include "data/coco_mask.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace flowclas::data;
  if (size < 3) return 0;
  const int height = 1 + data[1] % 64, width = 1 + data[2] % 64;
  const uint8_t* p = data + 3;
  const size_t n = size - 3;
  if (data[0] % 2 == 0) {
    const std::string s = flowclas::fuzz::Text(p, n);
    std::vector<int64_t> counts;
    try {
      counts = ParseRleString(s, "fuzz");
    } catch (const std::runtime_error&) {
      return 0;
    }
    if (ParseRleString(EncodeRleString(counts), "fuzz") != counts) __builtin_trap();
    flowclas::fuzz::ExpectOnlyRuntimeErrors([&] {
      const cv::Mat m = DecodeRle(counts, height, width, "fuzz");
      if (EncodeRle(m).size() > counts.size() + 1) __builtin_trap();
    });
  } else {
    std::vector<std::vector<double>> polygons(1);
    for (size_t i = 0; i + 4 <= n; i += 4) {
      int16_t x, y;
      std::memcpy(&x, p + i, 2);
      std::memcpy(&y, p + i + 2, 2);
      if (x == 0 && y == 0) {
        polygons.emplace_back();
        continue;
      }
      polygons.back().push_back(x / 4.0);
      polygons.back().push_back(y / 4.0);
    }
    flowclas::fuzz::ExpectOnlyRuntimeErrors(
        [&] { (void)RasterizePolygons(polygons, height, width, "fuzz"); });
  }
  return 0;
}
