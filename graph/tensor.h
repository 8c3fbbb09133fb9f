#ifndef FLOWCLAS_GRAPH_TENSOR_H_
#define FLOWCLAS_GRAPH_TENSOR_H_

// Tensor<S>: a contiguous, row-major block of scalars with a Shape (NCHW when 4-D).
//
// S is float for training and inference, double for gradient checks, and ceres::Jet<double, N>
// when a test pushes forward-mode derivatives through an op (see graph/scalar.h). The same
// kernel code serves all of them.
//
// A Tensor is a *handle*: copying one shares its storage (like a shared_ptr), which is what lets
// ops save their inputs for backward and reshape without copying. Ops never write into their
// inputs; Clone() makes an independent copy when you need to mutate one.
//
//   Tensor<float> x(Shape{2, 3, 4, 5});        // zero-filled
//   auto y = Tensor<float>::Uninitialized(x.shape());  // for a kernel that writes every entry
//   x.at(1, 2, 3, 4) = 1.f;                    // NCHW element access
//   Tensor<float> v = x.Reshaped(Shape{6, 20}); // same storage, new shape
//   auto m = x.Matrix(6, 20);                  // Eigen row-major map for the math

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <utility>
#include <vector>

#include "graph/aligned_buffer.h"
#include "graph/shape.h"

namespace flowclas {

template <typename S>
class Tensor {
 public:
  using Scalar = S;
  // 64-byte aligned, whatever malloc and the build's Eigen settings give (graph/aligned_buffer.h).
  using Storage = AlignedBuffer<S>;
  using MatrixMap = Eigen::Map<Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>;
  using ConstMatrixMap =
      Eigen::Map<const Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>;
  using VectorMap = Eigen::Map<Eigen::Matrix<S, Eigen::Dynamic, 1>>;
  using ConstVectorMap = Eigen::Map<const Eigen::Matrix<S, Eigen::Dynamic, 1>>;

  Tensor() = default;  // undefined: no storage (defined() is false)
  explicit Tensor(const Shape& shape) : Tensor(shape, S(0)) {}
  Tensor(const Shape& shape, const S& fill)
      : shape_(shape), storage_(std::make_shared<Storage>(shape.numel(), fill)) {}
  // A tensor whose entries are unspecified until written (for float and double; jets start at
  // zero). Only for a kernel that writes every entry before anything reads one: it saves the
  // zero-fill, a pass over memory as long as the kernel's own.
  static Tensor Uninitialized(const Shape& shape) {
    Tensor t;
    t.shape_ = shape;
    t.storage_ = std::make_shared<Storage>(shape.numel());
    return t;
  }
  // Takes ownership of `values`, which must hold shape.numel() entries.
  Tensor(const Shape& shape, std::vector<S> values) : shape_(shape) {
    if (static_cast<int64_t>(values.size()) != shape.numel())
      ThrowShapeError("Tensor", std::to_string(values.size()) + " values for shape", shape);
    storage_ = std::make_shared<Storage>(values.begin(), values.end());
  }

  bool defined() const { return storage_ != nullptr; }
  const Shape& shape() const { return shape_; }
  int64_t numel() const { return shape_.numel(); }
  int rank() const { return shape_.rank(); }
  int64_t dim(int axis) const { return shape_[axis]; }

  S* data() { return storage_->data(); }
  const S* data() const { return storage_->data(); }
  S& operator[](int64_t i) { return (*storage_)[i]; }
  const S& operator[](int64_t i) const { return (*storage_)[i]; }

  // Element of a 4-D (NCHW) tensor; also valid for lower ranks with the leading indices 0.
  S& at(int64_t n, int64_t c, int64_t h, int64_t w) { return data()[Offset(n, c, h, w)]; }
  const S& at(int64_t n, int64_t c, int64_t h, int64_t w) const {
    return data()[Offset(n, c, h, w)];
  }

  // Eigen views (row-major) over the whole storage; rows * cols must equal numel().
  MatrixMap Matrix(int64_t rows, int64_t cols) {
    CheckMatrix(rows, cols);
    return MatrixMap(data(), rows, cols);
  }
  ConstMatrixMap Matrix(int64_t rows, int64_t cols) const {
    CheckMatrix(rows, cols);
    return ConstMatrixMap(data(), rows, cols);
  }
  VectorMap Vector() { return VectorMap(data(), numel()); }
  ConstVectorMap Vector() const { return ConstVectorMap(data(), numel()); }

  // The same storage seen with another shape of the same element count.
  Tensor Reshaped(const Shape& shape) const {
    if (shape.numel() != numel()) ThrowShapeError("Reshape", "element counts differ", shape_, shape);
    Tensor t = *this;
    t.shape_ = shape;
    return t;
  }
  Tensor Clone() const {
    Tensor t;
    t.shape_ = shape_;
    if (storage_) t.storage_ = std::make_shared<Storage>(*storage_);
    return t;
  }
  void Fill(const S& v) { std::fill(storage_->begin(), storage_->end(), v); }
  // True when both handles share one storage.
  bool SharesStorageWith(const Tensor& o) const { return storage_ == o.storage_; }
  // True when no other handle shares this storage (it may then be adopted and written to).
  bool unique() const { return storage_.use_count() == 1; }

 private:
  int64_t Offset(int64_t n, int64_t c, int64_t h, int64_t w) const {
    const int r = shape_.rank();
    const int64_t d1 = r >= 3 ? shape_[r - 3] : 1, d2 = r >= 2 ? shape_[r - 2] : 1,
                  d3 = r >= 1 ? shape_[r - 1] : 1;
    return ((n * d1 + c) * d2 + h) * d3 + w;
  }
  void CheckMatrix(int64_t rows, int64_t cols) const {
    if (rows * cols != numel())
      ThrowShapeError("Tensor::Matrix", "view " + std::to_string(rows) + "x" +
                                            std::to_string(cols) + " does not match",
                      shape_);
  }

  Shape shape_;
  std::shared_ptr<Storage> storage_;
};

// Element-wise conversion, e.g. double -> float for the float/double agreement tests.
template <typename To, typename From>
Tensor<To> Cast(const Tensor<From>& t) {
  auto out = Tensor<To>::Uninitialized(t.shape());
  for (int64_t i = 0; i < t.numel(); ++i) out[i] = static_cast<To>(t[i]);
  return out;
}

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_TENSOR_H_
