#ifndef FLOWCLAS_APPS_PROGRESS_H_
#define FLOWCLAS_APPS_PROGRESS_H_

// A progress line for long work: on a terminal it redraws one line in place,
//   step 120/2000  loss 1.234  ml 3.1e+02 con 0.71 ce 0.42 lov 0.11  lr 4.0e-05  3.2 it/s  ETA 9m48s
// otherwise (a log file, CI) it prints a plain line every `every` steps and at the end.

#include <chrono>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace flowclas::apps {

class Progress {
 public:
  Progress(int64_t first_step, int64_t total_steps, int every = 10);
  // `terms`: named values shown after the step, e.g. {"loss", 1.2}, {"ml", 310}.
  void Update(int64_t step, const std::vector<std::pair<std::string, double>>& terms);
  void Finish();
  double iterations_per_second() const;

 private:
  int64_t first_, total_;
  int every_;
  bool tty_;
  int64_t last_step_ = -1;
  std::chrono::steady_clock::time_point start_;
};

// "9m48s", "1h02m", "12s".
std::string FormatDuration(double seconds);

}  // namespace flowclas::apps

#endif  // FLOWCLAS_APPS_PROGRESS_H_
