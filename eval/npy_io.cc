#include "eval/npy_io.h"

#include <cctype>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "graph/atomic_file.h"

namespace flowclas::eval {

namespace {

[[noreturn]] void Fail(const std::string& path, const std::string& what) {
  throw std::runtime_error(path + ": " + what);
}

// The value of `key` in the header dict, as written (e.g. "'<f4'", "False", "(3, 4)"). Parsed by
// hand: std::regex recurses per character in libstdc++, so a long hostile header could overflow
// the stack.
std::string HeaderField(const std::string& header, const std::string& key,
                        const std::string& path) {
  auto fail = [&]() -> std::string {
    Fail(path, "npy header has no readable '" + key + "' field: " + header.substr(0, 200));
  };
  const std::string quoted = "'" + key + "'";
  size_t at = header.find(quoted);
  if (at == std::string::npos) return fail();
  at += quoted.size();
  auto skip_spaces = [&] {
    while (at < header.size() && std::isspace(static_cast<unsigned char>(header[at]))) ++at;
  };
  skip_spaces();
  if (at >= header.size() || header[at] != ':') return fail();
  ++at;
  skip_spaces();
  if (at >= header.size()) return fail();
  const char open = header[at];
  if (open == '\'' || open == '(') {
    const size_t end = header.find(open == '(' ? ')' : '\'', at + 1);
    if (end == std::string::npos) return fail();
    return header.substr(at, end - at + 1);
  }
  for (const char* word : {"True", "False"})
    if (header.compare(at, std::strlen(word), word) == 0) return word;
  return fail();
}

}  // namespace

void WriteNpy(const std::string& path, const cv::Mat& map) {
  if (map.type() != CV_32FC1 || map.empty()) {
    Fail(path, "WriteNpy needs a non-empty CV_32FC1 map");
  }
  std::ostringstream dict;
  dict << "{'descr': '<f4', 'fortran_order': False, 'shape': (" << map.rows << ", " << map.cols
       << "), }";
  std::string header = dict.str();
  const size_t preamble = 10;  // magic (6) + version (2) + header length (2)
  const size_t total = ((preamble + header.size() + 1 + 63) / 64) * 64;
  header.append(total - preamble - header.size() - 1, ' ');
  header.push_back('\n');
  std::string bytes = "\x93NUMPY";
  bytes.push_back('\x01');
  bytes.push_back('\x00');
  const uint16_t len = static_cast<uint16_t>(header.size());
  bytes.push_back(static_cast<char>(len & 0xff));
  bytes.push_back(static_cast<char>(len >> 8));
  bytes += header;
  const size_t row_bytes = static_cast<size_t>(map.cols) * sizeof(float);
  for (int r = 0; r < map.rows; ++r) {
    bytes.append(reinterpret_cast<const char*>(map.ptr<float>(r)),
                 row_bytes);  // little-endian host
  }
  WriteFileAtomically(path, bytes);
}

cv::Mat ReadNpy(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) Fail(path, "cannot open .npy file");
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return ParseNpy(bytes, path);
}

cv::Mat ParseNpy(const std::string& bytes, const std::string& path) {
  if (bytes.size() < 10 || std::memcmp(bytes.data(), "\x93NUMPY", 6) != 0) {
    Fail(path, "not a .npy file (missing the \\x93NUMPY magic)");
  }
  const int major = static_cast<unsigned char>(bytes[6]);
  size_t header_len;
  size_t offset;
  if (major == 1) {
    header_len = static_cast<unsigned char>(bytes[8]) |
                 (static_cast<size_t>(static_cast<unsigned char>(bytes[9])) << 8);
    offset = 10;
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) Fail(path, "truncated .npy header");
    header_len = 0;
    for (int i = 0; i < 4; ++i) {
      header_len |= static_cast<size_t>(static_cast<unsigned char>(bytes[8 + i])) << (8 * i);
    }
    offset = 12;
  } else {
    Fail(path, "unsupported .npy format version " + std::to_string(major));
  }
  if (bytes.size() < offset + header_len) Fail(path, "truncated .npy header");
  const std::string header(bytes.data() + offset, header_len);
  const std::string descr = HeaderField(header, "descr", path);
  const std::string fortran = HeaderField(header, "fortran_order", path);
  const std::string shape_text = HeaderField(header, "shape", path);
  if (fortran != "False") Fail(path, "Fortran-order arrays are not supported");
  size_t item = 0;
  if (descr == "'<f4'") {
    item = 4;
  } else if (descr == "'<f8'") {
    item = 8;
  } else {
    Fail(path, "dtype " + descr + " is not supported (float32 '<f4' or float64 '<f8')");
  }
  // Dimensions are parsed by hand, capped at 10 digits: std::stoll would throw std::out_of_range
  // (not the documented error) on a longer one, and products are checked before they can overflow.
  std::vector<int64_t> shape;
  for (size_t i = 0; i < shape_text.size();) {
    if (!std::isdigit(static_cast<unsigned char>(shape_text[i]))) {
      ++i;
      continue;
    }
    int64_t v = 0;
    int digits = 0;
    for (; i < shape_text.size() && std::isdigit(static_cast<unsigned char>(shape_text[i])); ++i) {
      if (++digits > 10) Fail(path, "shape " + shape_text + " is too large");
      v = v * 10 + (shape_text[i] - '0');
    }
    shape.push_back(v);
  }
  int64_t rows = 0;
  int64_t cols = 0;
  if (shape.size() == 2) {
    rows = shape[0];
    cols = shape[1];
  } else if (shape.size() == 1) {
    rows = 1;
    cols = shape[0];
  } else if (shape.size() == 3 && shape[0] == 1) {
    rows = shape[1];
    cols = shape[2];
  } else {
    Fail(path, "shape " + shape_text + " is not a 2-D map ((H, W), (N,) or (1, H, W))");
  }
  if (rows <= 0 || cols <= 0) Fail(path, "shape " + shape_text + " is empty");
  // Rows and columns are cv::Mat ints, and the map must fit in the file we hold.
  if (rows > INT32_MAX || cols > INT32_MAX ||
      static_cast<uint64_t>(rows) > bytes.size() / static_cast<uint64_t>(cols) / item)
    Fail(path, "shape " + shape_text + " is too large for its " + std::to_string(bytes.size()) +
                   "-byte file");
  const size_t data_bytes = static_cast<size_t>(rows * cols) * item;
  const size_t data_at = offset + header_len;
  if (bytes.size() - data_at != data_bytes) {
    Fail(path, "holds " + std::to_string(bytes.size() - data_at) + " data bytes, shape " +
                   shape_text + " needs " + std::to_string(data_bytes) + " (truncated?)");
  }
  cv::Mat out(static_cast<int>(rows), static_cast<int>(cols), CV_32FC1);
  if (item == 4) {
    std::memcpy(out.ptr<float>(0), bytes.data() + data_at, data_bytes);
  } else {
    cv::Mat wide(static_cast<int>(rows), static_cast<int>(cols), CV_64FC1);
    std::memcpy(wide.ptr<double>(0), bytes.data() + data_at, data_bytes);
    wide.convertTo(out, CV_32F);
  }
  return out;
}

}  // namespace flowclas::eval
