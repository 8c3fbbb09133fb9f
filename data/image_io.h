#ifndef FLOWCLAS_DATA_IMAGE_IO_H_
#define FLOWCLAS_DATA_IMAGE_IO_H_

// Reading images and label maps by their *content*, never by their file name.
//
// Benchmarks lie about their formats: the SMIYC AnomalyTrack files are JPEG bytes named .png,
// ObstacleTrack ships WebP. So a file is read into memory, its format is recognised from its
// first bytes (PNG, JPEG, WebP or BMP; anything else is refused), checked for truncation (a PNG
// must end with its IEND chunk, a JPEG with an EOI marker, a WebP must be as long as its RIFF
// header says), its declared size is read from its header and checked against a pixel limit
// (MaxImagePixels, default 100 megapixels) *before* anything is allocated, and it is decoded with
// cv::imdecode.
//
// Why a closed list of formats: an image is outside bytes, and a decoder allocates what the header
// says. For the four formats here the declared width and height are read first (a 20-byte file
// claiming 60000 x 60000 pixels is refused instead of costing 10 GB); OpenCV's own bound
// (OPENCV_IO_MAX_IMAGE_PIXELS, 2^30 pixels) is fixed when the library loads and far too high.
// Other codecs OpenCV carries (TIFF, OpenEXR, JPEG 2000, Sun raster, ...) are never reached.
//
//   cv::Mat rgb = ReadImage("smiyc/images/0.png");          // CV_8UC3, RGB order, JPEG inside
//   cv::Mat y = ReadLabel("smiyc/labels_masks/0.png");       // CV_8UC1
//   CheckSameSize(rgb, y, "smiyc/labels_masks/0.png");       // throws if they differ
//
// Conventions of the whole data library: images are 8-bit RGB (CV_8UC3, R first: OpenCV's own
// BGR is converted once here); label maps are 8-bit single channel (CV_8UC1). Every error is a
// std::runtime_error whose message starts with the file's path.

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace flowclas::data {

enum class ImageFormat { kUnknown, kPng, kJpeg, kWebp, kBmp };

// The format recognised from the leading bytes ("magic numbers").
ImageFormat SniffFormat(const std::vector<unsigned char>& bytes);
const char* FormatName(ImageFormat format);

// The largest width x height a decoder accepts (process-wide; default kDefaultMaxImagePixels).
// Binaries raise it with a flag for panoramas or aerial tiles; it applies to images and labels.
constexpr int64_t kDefaultMaxImagePixels = 100'000'000;
int64_t MaxImagePixels();
void SetMaxImagePixels(int64_t pixels);  // throws std::invalid_argument unless > 0

// The width x height the header declares (cv::Size{-1, -1} when the header is too short or
// malformed to say). Reads only the first bytes; nothing is decoded.
cv::Size DeclaredSize(const std::vector<unsigned char>& bytes, ImageFormat format);

// The whole file; throws naming the path when it is missing, unreadable or empty.
std::vector<unsigned char> ReadFileBytes(const std::string& path);

// Throws naming `name` when the bytes of a recognised format are cut short.
void CheckComplete(const std::vector<unsigned char>& bytes, ImageFormat format,
                   const std::string& name);

// Decodes with every check above and nothing converted: OpenCV's channel order (BGR), depth and
// channel count as stored. For readers with conventions of their own (eval/'s 16-bit mask ids).
cv::Mat DecodeUnchanged(const std::vector<unsigned char>& bytes, const std::string& name);
cv::Mat ReadUnchanged(const std::string& path);

// Decodes an image to CV_8UC3 RGB (gray is expanded, alpha dropped, 16-bit scaled down).
cv::Mat DecodeImage(const std::vector<unsigned char>& bytes, const std::string& name);
cv::Mat ReadImage(const std::string& path);

// Decodes a label map to CV_8UC1. A 3- or 4-channel file is accepted only when its colour
// channels are equal everywhere (a gray map saved as RGB); a colour-coded map is an error, as is
// a 16-bit one (label values must fit 0..255).
cv::Mat DecodeLabel(const std::vector<unsigned char>& bytes, const std::string& name);
cv::Mat ReadLabel(const std::string& path);

// Throws "<label_name>: label map is WxH but its image is WxH" when sizes differ.
void CheckSameSize(const cv::Mat& image, const cv::Mat& label, const std::string& label_name);

// Writes an RGB (CV_8UC3) or gray (CV_8UC1) image as PNG; throws naming the path on failure.
void WritePng(const std::string& path, const cv::Mat& image);

}  // namespace flowclas::data

#endif  // FLOWCLAS_DATA_IMAGE_IO_H_
