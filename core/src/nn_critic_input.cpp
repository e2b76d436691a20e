// The critic's input form (dgcs/nn/model.h CriticInput): names, sizes, validation, and the form
// chosen for a problem's variables from training rows.
#include <algorithm>
#include <cmath>
#include <string>

#include "dgcs/error.h"
#include "dgcs/nn/model.h"

namespace dgcs::nn {

const char* input_kind_name(InputKind kind) {
  switch (kind) {
    case InputKind::kAffine: return "affine";
    case InputKind::kRotation: return "rotation";
    case InputKind::kAngle: return "angle";
  }
  return "?";
}

InputKind input_kind_from_name(const std::string& name) {
  if (name == "affine") return InputKind::kAffine;
  if (name == "rotation") return InputKind::kRotation;
  if (name == "angle") return InputKind::kAngle;
  throw Error("unknown critic input kind '" + name + "' (known: affine, rotation, angle)");
}

int input_kind_out_size(InputKind kind, int in_size) {
  switch (kind) {
    case InputKind::kAffine: return in_size;
    case InputKind::kRotation: return 6;
    case InputKind::kAngle: return 2;
  }
  return 0;
}

int critic_input_dim(const CriticInput& input, int x_dim) {
  if (input.identity()) return x_dim;
  int n = 0;
  for (const InputSegment& s : input.segments) n += input_kind_out_size(s.kind, s.size);
  return n;
}

void validate_critic_input(const CriticInput& input, int x_dim) {
  if (input.identity()) return;
  int at = 0;
  for (std::size_t i = 0; i < input.segments.size(); ++i) {
    const InputSegment& s = input.segments[i];
    const std::string p = "segments[" + std::to_string(i) + "] (" + input_kind_name(s.kind) + "): ";
    DGCS_CHECK(s.offset == at, p + "starts at " + std::to_string(s.offset) + ", expected " + std::to_string(at) + " (segments tile x in order)");
    DGCS_CHECK(s.size >= 1 && s.offset + s.size <= x_dim, p + "does not fit x (" + std::to_string(x_dim) + " values)");
    switch (s.kind) {
      case InputKind::kAffine:
        DGCS_CHECK(int(s.a.size()) == s.size && int(s.b.size()) == s.size, p + "needs one centre and one scale per value");
        for (float b : s.b) DGCS_CHECK(std::isfinite(b) && b > 0, p + "every scale must be finite and > 0");
        for (float a : s.a) DGCS_CHECK(std::isfinite(a), p + "every centre must be finite");
        break;
      case InputKind::kRotation:
        DGCS_CHECK(s.size == 4, p + "takes a quaternion (4 values)");
        DGCS_CHECK(s.a.empty() && s.b.empty(), p + "has no parameters");
        break;
      case InputKind::kAngle:
        DGCS_CHECK(s.size == 1, p + "takes one angle");
        DGCS_CHECK(s.a.size() == 1 && std::isfinite(s.a[0]) && s.b.empty(), p + "needs one finite nominal angle");
        break;
    }
    at += s.size;
  }
  DGCS_CHECK(at == x_dim, "the segments cover " + std::to_string(at) + " of x's " + std::to_string(x_dim) + " values");
}

CriticInput critic_input_for_variables(const std::vector<VariableInfo>& variables, int x_dim, const float* x, std::int64_t rows) {
  DGCS_CHECK(rows >= 0 && (rows == 0 || x != nullptr), "critic_input_for_variables: rows without data");
  CriticInput c;
  auto affine = [&](int offset, int size, float min_scale) {
    InputSegment s;
    s.kind = InputKind::kAffine;
    s.offset = offset;
    s.size = size;
    for (int k = offset; k < offset + size; ++k) {
      double mean = 0, sq = 0;
      for (std::int64_t r = 0; r < rows; ++r) mean += x[r * x_dim + k];
      if (rows > 0) mean /= double(rows);
      for (std::int64_t r = 0; r < rows; ++r) sq += (x[r * x_dim + k] - mean) * (x[r * x_dim + k] - mean);
      const double sd = rows > 0 ? std::sqrt(sq / double(rows)) : 1.0;
      s.a.push_back(float(mean));
      s.b.push_back(std::max(min_scale, float(sd)));
    }
    c.segments.push_back(s);
  };
  auto angle = [&](int offset) {
    double sc = 0, ss = 0;
    for (std::int64_t r = 0; r < rows; ++r) sc += std::cos(x[r * x_dim + offset]), ss += std::sin(x[r * x_dim + offset]);
    InputSegment s;
    s.kind = InputKind::kAngle;
    s.offset = offset;
    s.size = 1;
    s.a = {rows > 0 && (sc != 0 || ss != 0) ? float(std::atan2(ss, sc)) : 0.f};
    c.segments.push_back(s);
  };
  int at = 0;
  for (const VariableInfo& v : variables) {
    DGCS_CHECK(v.offset == at && v.size >= 1 && v.offset + v.size <= x_dim,
               "critic_input_for_variables: variable " + v.name + " does not continue the layout at " + std::to_string(at));
    if (v.kind == "pose_wxyz") {
      DGCS_CHECK(v.size == 7, "critic_input_for_variables: variable " + v.name + " (pose_wxyz) must have 7 values");
      affine(v.offset, 3, kMinPositionScale);
      InputSegment r;
      r.kind = InputKind::kRotation;
      r.offset = v.offset + 3;
      r.size = 4;
      c.segments.push_back(r);
    } else if (v.kind == "joints") {
      affine(v.offset, v.size, kMinJointScale);
    } else if (v.kind == "base_se2") {
      DGCS_CHECK(v.size == 3, "critic_input_for_variables: variable " + v.name + " (base_se2) must have 3 values");
      affine(v.offset, 2, kMinPositionScale);
      angle(v.offset + 2);
    } else {
      affine(v.offset, v.size, kMinPositionScale);
    }
    at += v.size;
  }
  DGCS_CHECK(at == x_dim, "critic_input_for_variables: the variables cover " + std::to_string(at) + " of " + std::to_string(x_dim) + " values");
  validate_critic_input(c, x_dim);
  return c;
}

}  // namespace dgcs::nn
