#include "apps/progress.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>

namespace flowclas::apps {

std::string FormatDuration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const int64_t s = static_cast<int64_t>(seconds + 0.5);
  char buf[32];
  if (s >= 3600)
    std::snprintf(buf, sizeof(buf), "%ldh%02ldm", static_cast<long>(s / 3600), static_cast<long>(s / 60 % 60));
  else if (s >= 60)
    std::snprintf(buf, sizeof(buf), "%ldm%02lds", static_cast<long>(s / 60), static_cast<long>(s % 60));
  else
    std::snprintf(buf, sizeof(buf), "%lds", static_cast<long>(s));
  return buf;
}

Progress::Progress(int64_t first_step, int64_t total_steps, int every)
    : first_(first_step), total_(total_steps), every_(every), tty_(isatty(STDERR_FILENO)),
      start_(std::chrono::steady_clock::now()) {}

double Progress::iterations_per_second() const {
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const int64_t done = last_step_ + 1 - first_;
  return elapsed > 0 && done > 0 ? done / elapsed : 0.0;
}

void Progress::Update(int64_t step, const std::vector<std::pair<std::string, double>>& terms) {
  last_step_ = step;
  const bool last = step + 1 == total_;
  if (!tty_ && !last && (step + 1 - first_) % every_ != 0) return;
  const double ips = iterations_per_second();
  std::string line = "step " + std::to_string(step + 1) + "/" + std::to_string(total_);
  char buf[64];
  for (const auto& [name, value] : terms) {
    std::snprintf(buf, sizeof(buf), "  %s %.4g", name.c_str(), value);
    line += buf;
  }
  std::snprintf(buf, sizeof(buf), "  %.2f it/s  ETA %s", ips,
                FormatDuration(ips > 0 ? (total_ - step - 1) / ips : NAN).c_str());
  line += buf;
  if (tty_)
    std::fprintf(stderr, "\r%s\033[K", line.c_str());
  else
    std::fprintf(stderr, "%s\n", line.c_str());
  std::fflush(stderr);
}

void Progress::Finish() {
  if (tty_ && last_step_ >= 0) std::fprintf(stderr, "\n");
}

}  // namespace flowclas::apps
