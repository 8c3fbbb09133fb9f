#include "graph/shape.h"

#include <sstream>
#include <stdexcept>

namespace flowclas {

Shape::Shape(std::initializer_list<int64_t> dims) {
  for (int64_t d : dims) Append(d);
}

void Shape::Append(int64_t d) {
  if (rank_ == kMaxRank) throw std::invalid_argument("Shape: more than 4 dimensions");
  if (d < 0) throw std::invalid_argument("Shape: negative dimension " + std::to_string(d));
  dims_[rank_++] = d;
}

int Shape::Axis(int axis, const char* op) const {
  const int a = axis < 0 ? axis + rank_ : axis;
  if (a < 0 || a >= rank_) {
    throw std::invalid_argument(std::string(op) + ": axis " + std::to_string(axis) +
                                " out of range for shape " + ToString());
  }
  return a;
}

int64_t Shape::operator[](int axis) const { return dims_[Axis(axis, "Shape[]")]; }
int64_t& Shape::operator[](int axis) { return dims_[Axis(axis, "Shape[]")]; }

bool Shape::operator==(const Shape& o) const {
  if (rank_ != o.rank_) return false;
  for (int i = 0; i < rank_; ++i)
    if (dims_[i] != o.dims_[i]) return false;
  return true;
}

std::string Shape::ToString() const {
  std::ostringstream s;
  s << "[";
  for (int i = 0; i < rank_; ++i) s << (i ? ", " : "") << dims_[i];
  s << "]";
  return s.str();
}

std::array<int64_t, Shape::kMaxRank> Shape::Strides(bool broadcast) const {
  std::array<int64_t, kMaxRank> st{};
  int64_t s = 1;
  for (int i = rank_ - 1; i >= 0; --i) {
    st[i] = (broadcast && dims_[i] == 1) ? 0 : s;
    s *= dims_[i];
  }
  return st;
}

Shape BroadcastShapes(const Shape& a, const Shape& b, const char* op) {
  const int r = std::max(a.rank(), b.rank());
  std::array<int64_t, Shape::kMaxRank> out{};
  for (int i = 0; i < r; ++i) {
    const int ia = a.rank() - r + i, ib = b.rank() - r + i;
    const int64_t da = ia >= 0 ? a[ia] : 1, db = ib >= 0 ? b[ib] : 1;
    if (da != db && da != 1 && db != 1) ThrowShapeError(op, "shapes do not broadcast", a, b);
    out[i] = da == 1 ? db : da;
  }
  return Shape(out.begin(), out.begin() + r);
}

void ThrowShapeError(const char* op, const std::string& what, const Shape& a, const Shape& b) {
  throw std::invalid_argument(std::string(op) + ": " + what + " (got " + a.ToString() + " and " +
                              b.ToString() + ")");
}

void ThrowShapeError(const char* op, const std::string& what, const Shape& a) {
  throw std::invalid_argument(std::string(op) + ": " + what + " (got " + a.ToString() + ")");
}

}  // namespace flowclas
