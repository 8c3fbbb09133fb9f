// Scores one image with a trained FlowCLAS run through the installed <flowclas/detector.h>:
// prints the image's largest anomaly score and the share of pixels at or above the threshold, and
// writes <image>_mask.png.
//
//   score_image runs/latest frame.png [threshold]

#include <flowclas/detector.h>

#include <cstdio>
#include <cstdlib>
#include <opencv2/imgcodecs.hpp>
#include <string>

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s RUN_FOLDER IMAGE [THRESHOLD]\n", argv[0]);
    return 2;
  }
  try {
    flowclas::DetectorOptions options;
    if (argc > 3) options.threshold = std::strtof(argv[3], nullptr);
    const flowclas::Detector detector(argv[1], options);
    const cv::Mat image = cv::imread(argv[2], cv::IMREAD_COLOR);  // BGR
    if (image.empty()) throw std::runtime_error(std::string(argv[2]) + ": cannot read the image");
    const flowclas::Detection d = detector.Score(image);
    double worst = 0;
    cv::minMaxLoc(d.anomaly, nullptr, &worst);
    const double share = cv::countNonZero(d.mask) / static_cast<double>(d.mask.total());
    const std::string mask_path = std::string(argv[2]) + "_mask.png";
    cv::imwrite(mask_path, d.mask);
    std::printf("%s: %d x %d, encoder %s, max anomaly %.4f, %.2f %% of pixels >= %.3f, mask %s\n",
                argv[2], image.cols, image.rows, detector.encoder_name().c_str(), worst,
                100 * share, detector.threshold(), mask_path.c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "score_image: %s\n", e.what());
    return 1;
  }
}
