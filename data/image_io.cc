#include "data/image_io.h"

#include <algorithm>
#include <cstdint>
#include <fstream>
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
  return ImageFormat::kUnknown;
}

const char* FormatName(ImageFormat format) {
  switch (format) {
    case ImageFormat::kPng: return "PNG";
    case ImageFormat::kJpeg: return "JPEG";
    case ImageFormat::kWebp: return "WebP";
    default: return "unknown";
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

namespace {

cv::Mat DecodeRaw(const std::vector<unsigned char>& bytes, const std::string& name) {
  const ImageFormat format = SniffFormat(bytes);
  CheckComplete(bytes, format, name);
  cv::Mat raw;
  try {
    raw = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    Fail(name, std::string("cannot decode ") + FormatName(format) + " data: " + e.what());
  }
  if (raw.empty())
    Fail(name, std::string("cannot decode image data (format ") + FormatName(format) + ")");
  return raw;
}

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
  cv::Mat m = To8Bit(DecodeRaw(bytes, name), name, false);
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
  cv::Mat m = To8Bit(DecodeRaw(bytes, name), name, true);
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
