#include "data/image_io.h"

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <fstream>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace flowclas::data {
namespace {

[[noreturn]] void Fail(const std::string& name, const std::string& what) {
  throw std::runtime_error(name + ": " + what);
}

bool StartsWith(const std::vector<unsigned char>& b, size_t at, const char* s, size_t n) {
  if (b.size() < at + n) return false;
  return std::equal(s, s + n, b.begin() + at,
                    [](char c, unsigned char u) { return static_cast<unsigned char>(c) == u; });
}

}  // namespace

ImageFormat SniffFormat(const std::vector<unsigned char>& b) {
  if (StartsWith(b, 0, "\x89PNG\r\n\x1a\n", 8)) return ImageFormat::kPng;
  if (b.size() >= 3 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF) return ImageFormat::kJpeg;
  if (StartsWith(b, 0, "RIFF", 4) && StartsWith(b, 8, "WEBP", 4)) return ImageFormat::kWebp;
  if (StartsWith(b, 0, "BM", 2)) return ImageFormat::kBmp;
  return ImageFormat::kUnknown;
}

const char* FormatName(ImageFormat format) {
  switch (format) {
    case ImageFormat::kPng: return "PNG";
    case ImageFormat::kJpeg: return "JPEG";
    case ImageFormat::kWebp: return "WebP";
    case ImageFormat::kBmp: return "BMP";
    default: return "unknown";
  }
}

namespace {

std::atomic<int64_t> max_image_pixels{kDefaultMaxImagePixels};

uint32_t Be16(const std::vector<unsigned char>& b, size_t at) {
  return uint32_t(b[at]) << 8 | b[at + 1];
}
uint32_t Be32(const std::vector<unsigned char>& b, size_t at) {
  return uint32_t(b[at]) << 24 | uint32_t(b[at + 1]) << 16 | uint32_t(b[at + 2]) << 8 | b[at + 3];
}
uint32_t Le16(const std::vector<unsigned char>& b, size_t at) {
  return uint32_t(b[at]) | uint32_t(b[at + 1]) << 8;
}
uint32_t Le24(const std::vector<unsigned char>& b, size_t at) {
  return uint32_t(b[at]) | uint32_t(b[at + 1]) << 8 | uint32_t(b[at + 2]) << 16;
}
uint32_t Le32(const std::vector<unsigned char>& b, size_t at) {
  return Le24(b, at) | uint32_t(b[at + 3]) << 24;
}

// Clamps to int, so that a declared 2^32 - 1 stays "huge" rather than wrapping negative.
cv::Size SizeOf(int64_t w, int64_t h) {
  const int64_t kMax = std::numeric_limits<int>::max();
  return {static_cast<int>(std::min(w, kMax)), static_cast<int>(std::min(h, kMax))};
}

// JPEG: walk the marker segments up to the first start-of-frame (SOF0..SOF15 except DHT C4,
// JPG C8 and DAC CC), whose payload holds precision, height, width.
cv::Size JpegSize(const std::vector<unsigned char>& b) {
  size_t p = 2;
  while (p + 4 <= b.size()) {
    if (b[p] != 0xFF) return {-1, -1};
    const unsigned char m = b[p + 1];
    if (m == 0xFF) {  // fill byte
      ++p;
      continue;
    }
    if (m == 0x01 || (m >= 0xD0 && m <= 0xD7)) {  // markers without a length
      p += 2;
      continue;
    }
    if (m == 0xD9 || m == 0xDA) return {-1, -1};  // end of image / scan before any frame
    const size_t len = Be16(b, p + 2);
    if (len < 2) return {-1, -1};
    if (m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC) {
      if (p + 9 > b.size() || len < 7) return {-1, -1};
      return SizeOf(Be16(b, p + 7), Be16(b, p + 5));
    }
    p += 2 + len;
  }
  return {-1, -1};
}

}  // namespace

int64_t MaxImagePixels() { return max_image_pixels.load(std::memory_order_relaxed); }

void SetMaxImagePixels(int64_t pixels) {
  if (pixels <= 0) throw std::invalid_argument("the image pixel limit must be positive");
  max_image_pixels.store(pixels, std::memory_order_relaxed);
}

cv::Size DeclaredSize(const std::vector<unsigned char>& b, ImageFormat format) {
  switch (format) {
    case ImageFormat::kPng:
      // Signature (8), then the IHDR chunk: length (4), "IHDR", width, height (big-endian).
      if (b.size() < 24 || !StartsWith(b, 12, "IHDR", 4)) return {-1, -1};
      return SizeOf(Be32(b, 16), Be32(b, 20));
    case ImageFormat::kJpeg:
      return JpegSize(b);
    case ImageFormat::kWebp:
      // The first chunk after "RIFF" size "WEBP": lossy "VP8 " (frame tag, start code 9D 01 2A,
      // 14-bit width and height), lossless "VP8L" (signature 2F, 14-bit width-1 and height-1) or
      // extended "VP8X" (24-bit canvas width-1 and height-1 at 24 and 27).
      if (StartsWith(b, 12, "VP8 ", 4)) {
        if (b.size() < 30 || b[23] != 0x9D || b[24] != 0x01 || b[25] != 0x2A) return {-1, -1};
        return SizeOf(Le16(b, 26) & 0x3FFF, Le16(b, 28) & 0x3FFF);
      }
      if (StartsWith(b, 12, "VP8L", 4)) {
        if (b.size() < 25 || b[20] != 0x2F) return {-1, -1};
        const uint32_t bits = Le32(b, 21);
        return SizeOf((bits & 0x3FFF) + 1, ((bits >> 14) & 0x3FFF) + 1);
      }
      if (StartsWith(b, 12, "VP8X", 4)) {
        if (b.size() < 30) return {-1, -1};
        return SizeOf(int64_t{Le24(b, 24)} + 1, int64_t{Le24(b, 27)} + 1);
      }
      return {-1, -1};
    case ImageFormat::kBmp: {
      // File header (14), then the DIB header: its size, then width and height (int32 in the
      // common headers, uint16 in the old 12-byte OS/2 one). A negative height means top-down.
      if (b.size() < 26) return {-1, -1};
      const uint32_t dib = Le32(b, 14);
      if (dib == 12) return SizeOf(Le16(b, 18), Le16(b, 20));
      if (dib < 40) return {-1, -1};
      const int64_t w = static_cast<int32_t>(Le32(b, 18));
      const int64_t h = static_cast<int32_t>(Le32(b, 22));
      return SizeOf(w < 0 ? -w : w, h < 0 ? -h : h);
    }
    default:
      return {-1, -1};
  }
}

std::vector<unsigned char> ReadFileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) Fail(path, "cannot open file (missing or unreadable)");
  std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)),
                                   std::istreambuf_iterator<char>());
  if (in.bad()) Fail(path, "read error");
  if (bytes.empty()) Fail(path, "file is empty");
  return bytes;
}

void CheckComplete(const std::vector<unsigned char>& b, ImageFormat format,
                   const std::string& name) {
  switch (format) {
    case ImageFormat::kPng:
      // The last chunk is IEND: length 0, type "IEND", CRC — 12 bytes from the end.
      if (b.size() < 20 || !StartsWith(b, b.size() - 8, "IEND", 4))
        Fail(name, "truncated PNG (no IEND chunk at the end)");
      break;
    case ImageFormat::kJpeg: {
      // Inside entropy-coded data 0xFF is always followed by 0x00 or a restart marker, so an
      // FF D9 pair near the end is the end-of-image marker. Some writers append a few bytes of
      // padding after it, hence the search window instead of the last two bytes only.
      const size_t window = std::min<size_t>(b.size(), 4096);
      bool found = false;
      for (size_t i = b.size() - window; i + 1 < b.size(); ++i)
        if (b[i] == 0xFF && b[i + 1] == 0xD9) found = true;
      if (!found) Fail(name, "truncated JPEG (no end-of-image marker)");
      break;
    }
    case ImageFormat::kWebp: {
      if (b.size() < 12) Fail(name, "truncated WebP header");
      const uint64_t riff = uint64_t(b[4]) | uint64_t(b[5]) << 8 | uint64_t(b[6]) << 16 |
                            uint64_t(b[7]) << 24;
      if (b.size() < riff + 8)
        Fail(name, "truncated WebP (" + std::to_string(b.size()) + " bytes, header says " +
                       std::to_string(riff + 8) + ")");
      break;
    }
    default:
      break;
  }
}

cv::Mat DecodeUnchanged(const std::vector<unsigned char>& bytes, const std::string& name) {
  const ImageFormat format = SniffFormat(bytes);
  if (format == ImageFormat::kUnknown)
    Fail(name, "not a PNG, JPEG, WebP or BMP image (unrecognised leading bytes)");
  CheckComplete(bytes, format, name);
  const cv::Size size = DeclaredSize(bytes, format);
  if (size.width <= 0 || size.height <= 0)
    Fail(name, std::string("malformed ") + FormatName(format) + " header (no readable size)");
  const int64_t pixels = int64_t{size.width} * size.height;
  if (pixels > MaxImagePixels())
    Fail(name, std::string(FormatName(format)) + " declares " + std::to_string(size.width) + "x" +
                   std::to_string(size.height) + " pixels, more than the limit of " +
                   std::to_string(MaxImagePixels()) + " (raise it with the pixel-limit flag)");
  cv::Mat raw;
  try {
    raw = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    Fail(name, std::string("cannot decode ") + FormatName(format) + " data: " + e.what());
  }
  if (raw.empty())
    Fail(name, std::string("cannot decode image data (format ") + FormatName(format) + ")");
  // The header is what was checked; a decoder that disagrees with it is not trusted either.
  if (int64_t{raw.cols} * raw.rows > MaxImagePixels())
    Fail(name, "decoded image is larger than the pixel limit");
  return raw;
}

cv::Mat ReadUnchanged(const std::string& path) { return DecodeUnchanged(ReadFileBytes(path), path); }

namespace {

cv::Mat To8Bit(const cv::Mat& m, const std::string& name, bool is_label) {
  if (m.depth() == CV_8U) return m;
  if (is_label) Fail(name, "label map is not 8-bit (values must fit 0..255)");
  cv::Mat out;
  if (m.depth() == CV_16U)
    m.convertTo(out, CV_8U, 1.0 / 257.0);
  else
    Fail(name, "unsupported pixel depth");
  return out;
}

}  // namespace

cv::Mat DecodeImage(const std::vector<unsigned char>& bytes, const std::string& name) {
  cv::Mat m = To8Bit(DecodeUnchanged(bytes, name), name, false);
  cv::Mat rgb;
  switch (m.channels()) {
    case 1: cv::cvtColor(m, rgb, cv::COLOR_GRAY2RGB); break;
    case 3: cv::cvtColor(m, rgb, cv::COLOR_BGR2RGB); break;
    case 4: cv::cvtColor(m, rgb, cv::COLOR_BGRA2RGB); break;
    default: Fail(name, "unsupported channel count " + std::to_string(m.channels()));
  }
  return rgb;
}

cv::Mat ReadImage(const std::string& path) { return DecodeImage(ReadFileBytes(path), path); }

cv::Mat DecodeLabel(const std::vector<unsigned char>& bytes, const std::string& name) {
  cv::Mat m = To8Bit(DecodeUnchanged(bytes, name), name, true);
  if (m.channels() == 1) return m;
  if (m.channels() != 3 && m.channels() != 4)
    Fail(name, "label map has " + std::to_string(m.channels()) + " channels");
  std::vector<cv::Mat> ch;
  cv::split(m, ch);
  if (cv::countNonZero(ch[0] != ch[1]) != 0 || cv::countNonZero(ch[0] != ch[2]) != 0)
    Fail(name, "label map is colour-coded (its channels differ); expected single-channel ids");
  return ch[0].clone();
}

cv::Mat ReadLabel(const std::string& path) { return DecodeLabel(ReadFileBytes(path), path); }

void CheckSameSize(const cv::Mat& image, const cv::Mat& label, const std::string& label_name) {
  if (image.size() != label.size())
    Fail(label_name, "label map is " + std::to_string(label.cols) + "x" +
                         std::to_string(label.rows) + " but its image is " +
                         std::to_string(image.cols) + "x" + std::to_string(image.rows));
}

void WritePng(const std::string& path, const cv::Mat& image) {
  cv::Mat out;
  if (image.type() == CV_8UC3)
    cv::cvtColor(image, out, cv::COLOR_RGB2BGR);
  else if (image.type() == CV_8UC1)
    out = image;
  else
    Fail(path, "WritePng wants CV_8UC3 (RGB) or CV_8UC1");
  bool ok = false;
  try {
    ok = cv::imwrite(path, out);
  } catch (const cv::Exception& e) {
    Fail(path, std::string("cannot write PNG: ") + e.what());
  }
  if (!ok) Fail(path, "cannot write PNG");
}

}  // namespace flowclas::data
