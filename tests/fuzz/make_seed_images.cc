// Writes the image and label seeds of tests/fuzz/corpus/ (run once; the output is committed):
//   g++ -std=c++17 tests/fuzz/make_seed_images.cc $(pkg-config --cflags --libs opencv4) -o /tmp/seeds
//   /tmp/seeds tests/fuzz/corpus
// Small images (8 x 6) in every accepted format and pixel layout, so that the fuzzer starts inside
// each decoder instead of having to discover the magic numbers.

#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

namespace {

void Write(const std::string& path, const cv::Mat& m, const std::string& ext,
           const std::vector<int>& params = {}) {
  std::vector<unsigned char> b;
  cv::imencode(ext, m, b, params);
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(b.data()), b.size());
}

}  // namespace

int main(int argc, char** argv) {
  const std::string out = argc > 1 ? argv[1] : "tests/fuzz/corpus";
  cv::Mat bgr(6, 8, CV_8UC3), gray(6, 8, CV_8UC1), bgra(6, 8, CV_8UC4), g16(6, 8, CV_16UC1);
  cv::randu(bgr, 0, 255);
  cv::randu(gray, 0, 3);
  cv::randu(bgra, 0, 255);
  cv::randu(g16, 0, 65535);
  cv::Mat gray3;
  cv::merge(std::vector<cv::Mat>{gray, gray, gray}, gray3);
  const std::string im = out + "/image/", lb = out + "/label/";
  Write(im + "rgb.png", bgr, ".png");
  Write(im + "rgba.png", bgra, ".png");
  Write(im + "gray16.png", g16, ".png");
  Write(im + "rgb.jpg", bgr, ".jpg", {cv::IMWRITE_JPEG_QUALITY, 80});
  Write(im + "progressive.jpg", bgr, ".jpg", {cv::IMWRITE_JPEG_PROGRESSIVE, 1});
  Write(im + "gray.jpg", gray, ".jpg");
  Write(im + "lossy.webp", bgr, ".webp", {cv::IMWRITE_WEBP_QUALITY, 80});
  Write(im + "lossless.webp", bgra, ".webp", {cv::IMWRITE_WEBP_QUALITY, 101});
  Write(im + "rgb.bmp", bgr, ".bmp");
  Write(lb + "ids.png", gray, ".png");
  Write(lb + "ids_as_rgb.png", gray3, ".png");
  Write(lb + "colour.png", bgr, ".png");
  Write(lb + "ids16.png", g16, ".png");
  Write(lb + "ids.webp", gray3, ".webp", {cv::IMWRITE_WEBP_QUALITY, 101});
  Write(lb + "ids.bmp", gray, ".bmp");
  return 0;
}
