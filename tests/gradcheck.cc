#include "tests/gradcheck.h"

#include <iomanip>

namespace flowclas::testing {

Tensor<double> RandomNormal(const Shape& shape, uint64_t seed, double mean, double stddev) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> d(mean, stddev);
  Tensor<double> t(shape);
  for (int64_t i = 0; i < t.numel(); ++i) t[i] = d(rng);
  return t;
}

Tensor<double> RandomUniform(const Shape& shape, uint64_t seed, double lo, double hi) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> d(lo, hi);
  Tensor<double> t(shape);
  for (int64_t i = 0; i < t.numel(); ++i) t[i] = d(rng);
  return t;
}

namespace internal {

bool Close(double a, double b, double atol, double rtol) {
  if (std::isnan(a) || std::isnan(b)) return false;
  return std::abs(a - b) <= atol + rtol * std::max(std::abs(a), std::abs(b));
}

::testing::AssertionResult Report(const std::vector<Mismatch>& bad, int64_t n_checked,
                                  const std::string& what) {
  std::ostringstream s;
  s << what << " failed on " << bad.size() << " of " << n_checked << " checks\n"
    << std::setw(30) << "check" << std::setw(7) << "input" << std::setw(9) << "index"
    << std::setw(16) << "analytic" << std::setw(16) << "numeric" << std::setw(12) << "abs err"
    << std::setw(12) << "rel err" << "\n";
  const size_t shown = std::min<size_t>(bad.size(), 20);
  for (size_t k = 0; k < shown; ++k) {
    const Mismatch& m = bad[k];
    const double abs_err = std::abs(m.analytic - m.numeric);
    const double rel_err = abs_err / std::max({std::abs(m.analytic), std::abs(m.numeric), 1e-300});
    s << std::setw(30) << m.check.substr(0, 29) << std::setw(7) << m.input << std::setw(9)
      << m.index << std::setprecision(9) << std::setw(16) << m.analytic << std::setw(16)
      << m.numeric << std::setprecision(3) << std::setw(12) << abs_err << std::setw(12) << rel_err
      << "\n";
  }
  if (bad.size() > shown) s << "... and " << bad.size() - shown << " more\n";
  return ::testing::AssertionFailure() << s.str();
}

}  // namespace internal
}  // namespace flowclas::testing
