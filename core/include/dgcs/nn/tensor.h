// A minimal owning tensor for the networks: a shape and a flat row-major buffer. Batches are
// [batch][...]; images NCHW. float32 in training and on the GPU (Tensor), double where the
// gradient checks need it (TensorT<double>). A TensorView is a pointer plus a shape, not owned.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dgcs/error.h"

namespace dgcs::nn {

using Shape = std::vector<std::int64_t>;

// Product of the dimensions (1 for the rank-0 shape {}). Throws on a negative dimension or
// when the count passes 2^62.
inline std::int64_t numel(const Shape& shape) {
  std::int64_t n = 1;
  for (std::int64_t d : shape) {
    if (d < 0) throw Error("nn: negative dimension in a shape");
    if (d != 0 && n > (std::int64_t(1) << 62) / d) throw Error("nn: a shape's element count overflows");
    n *= d;
  }
  return n;
}

// "[4, 64, 128]".
inline std::string shape_str(const Shape& shape) {
  std::string s = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

template <class T>
struct TensorView {
  T* data = nullptr;
  Shape shape;
  std::int64_t size() const { return numel(shape); }
  T& operator[](std::int64_t i) const { return data[i]; }
};

template <class T>
class TensorT {
 public:
  TensorT() = default;
  explicit TensorT(Shape shape, T fill = T(0)) : shape_(std::move(shape)), data_(std::size_t(numel(shape_)), fill) {}
  TensorT(Shape shape, std::vector<T> data) : shape_(std::move(shape)), data_(std::move(data)) {
    DGCS_CHECK(std::int64_t(data_.size()) == numel(shape_), "nn::Tensor: " + std::to_string(data_.size()) +
                                                                " values for shape " + shape_str(shape_));
  }

  const Shape& shape() const { return shape_; }
  std::int64_t dim(int i) const { return shape_.at(std::size_t(i)); }
  int rank() const { return int(shape_.size()); }
  std::int64_t size() const { return std::int64_t(data_.size()); }
  T* data() { return data_.data(); }
  const T* data() const { return data_.data(); }
  std::vector<T>& values() { return data_; }
  const std::vector<T>& values() const { return data_; }
  T& operator[](std::int64_t i) { return data_[std::size_t(i)]; }
  const T& operator[](std::int64_t i) const { return data_[std::size_t(i)]; }

  TensorView<T> view() { return {data_.data(), shape_}; }
  TensorView<const T> view() const { return {data_.data(), shape_}; }
  // Row `i` of the leading dimension (e.g. one sample of a batch), as a view.
  TensorView<const T> row(std::int64_t i) const {
    DGCS_CHECK(rank() >= 1 && i >= 0 && i < shape_[0], "nn::Tensor::row: index out of range");
    Shape s(shape_.begin() + 1, shape_.end());
    return {data_.data() + i * numel(s), s};
  }

 private:
  Shape shape_;
  std::vector<T> data_;
};

using Tensor = TensorT<float>;

}  // namespace dgcs::nn
