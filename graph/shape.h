#ifndef FLOWCLAS_GRAPH_SHAPE_H_
#define FLOWCLAS_GRAPH_SHAPE_H_

// Shape: the extent of a tensor, at most four dimensions, read as NCHW when it has four.
//
//   Shape s{4, 256, 32, 64};   // B x C x H x W feature map
//   Shape v{512, 128};         // (B*H*W) x C' pixel vectors
//   s.numel() == 4*256*32*64;  s[1] == 256;  s.ToString() == "[4, 256, 32, 64]"
//
// Storage is row-major (the last dimension is contiguous). A rank-0 shape is a scalar with one
// element. Broadcasting follows NumPy: shapes are aligned on the right, and a dimension of size 1
// stretches to the other operand's size.

#include <array>
#include <cstdint>
#include <initializer_list>
#include <string>

namespace flowclas {

class Shape {
 public:
  static constexpr int kMaxRank = 4;

  Shape() = default;  // scalar
  Shape(std::initializer_list<int64_t> dims);
  template <typename It>
  Shape(It begin, It end) {
    for (It it = begin; it != end; ++it) Append(*it);
  }

  int rank() const { return rank_; }
  int64_t operator[](int axis) const;  // axis may be negative: -1 is the last dimension
  int64_t& operator[](int axis);
  int64_t numel() const {  // inline: loops test `i < t.numel()`, and the compiler hoists it
    int64_t n = 1;
    for (int i = 0; i < rank_; ++i) n *= dims_[i];
    return n;
  }
  bool operator==(const Shape& o) const;
  bool operator!=(const Shape& o) const { return !(*this == o); }
  std::string ToString() const;  // "[4, 256, 32, 64]"

  // Row-major strides in elements; a size-1 dimension gets stride 0 when `broadcast` is set, so the
  // same index arithmetic walks a broadcast operand.
  std::array<int64_t, kMaxRank> Strides(bool broadcast = false) const;

  // Normalises a possibly negative axis and throws (naming `op`) when it is out of range.
  int Axis(int axis, const char* op) const;

 private:
  void Append(int64_t d);
  std::array<int64_t, kMaxRank> dims_{};
  int rank_ = 0;
};

// The NumPy broadcast of a and b; throws std::invalid_argument naming `op` and both shapes when
// they are incompatible.
Shape BroadcastShapes(const Shape& a, const Shape& b, const char* op);

// Throws std::invalid_argument "<op>: <what> (got <a> and <b>)". Every op uses it so that shape
// errors read the same everywhere.
[[noreturn]] void ThrowShapeError(const char* op, const std::string& what, const Shape& a,
                                  const Shape& b);
[[noreturn]] void ThrowShapeError(const char* op, const std::string& what, const Shape& a);

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_SHAPE_H_
