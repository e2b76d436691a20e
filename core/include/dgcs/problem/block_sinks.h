// The block protocol of the constraint templates (pick_place_eval.h, handover_eval.h,
// assembly_eval.h), written once. A template evaluates its blocks in order through a sink:
//   T* Sink::begin(int kind, int index, int rows, int var_mask, T*& J)
// returns the block's f (rows values) and sets J to its Jacobian (rows x block_cols(var_mask),
// row-major, zeroed; columns: the variables of var_mask in ascending order), or J = nullptr when
// the sink wants no Jacobian. A sink may also skip a block: begin returns f = nullptr and the
// template computes nothing of that block (work shared by several blocks, such as the forward
// kinematics, is still done); it still calls begin for every block, in the same order, so a sink
// that counts rows knows where each block sits (LaneSink deals the blocks to a warp's lanes with
// this). A task describes its variables by a traits class Vars with
//   static constexpr int kCount;             // number of variables (bits of a var_mask)
//   DGCS_HD static constexpr int size(int v); // numbers in variable v
// VarSizes<7, 7, 3, ...> is that class for a list of variable sizes, with the offsets and a
// block's columns as members (every task's Vars is one).
//
// A task's whole evaluation template is then one description type (task_problem.h uses it on
// the host, kernels/ instantiates the batched CUDA kernels from it):
//   struct Eval {
//     using Vars = blocks::VarSizes<...>;
//     template <class T> using Params = ...;   // plain data, copyable to the device
//     template <class T, class Sink> DGCS_HD static void evaluate(const Params<T>&, const T* x, Sink&);
//   };
#pragma once

#include <vector>

#include "dgcs/math/se3.h"  // DGCS_HD

namespace dgcs::blocks {

// The variables of a task by their sizes, in order.
template <int... Sizes>
struct VarSizes {
  static constexpr int kCount = sizeof...(Sizes);
  static constexpr int kNumX = (0 + ... + Sizes);  // numbers in x
  DGCS_HD static constexpr int size(int v) {
    const int s[kCount] = {Sizes...};
    return s[v];
  }
  DGCS_HD static constexpr int offset(int v) {  // first number of variable v in x
    int o = 0;
    for (int i = 0; i < v; ++i) o += size(i);
    return o;
  }
  // the columns of a block over var_mask, and the first column of `var` inside it
  DGCS_HD static constexpr int cols(int var_mask) {
    int c = 0;
    for (int v = 0; v < kCount; ++v)
      if (var_mask & (1 << v)) c += size(v);
    return c;
  }
  DGCS_HD static constexpr int col(int var_mask, int var) {
    int c = 0;
    for (int v = 0; v < var; ++v)
      if (var_mask & (1 << v)) c += size(v);
    return c;
  }
};

// The columns of a block over the variables of var_mask.
template <class Vars>
DGCS_HD int block_cols(int var_mask) {
  int c = 0;
  for (int v = 0; v < Vars::kCount; ++v)
    if (var_mask & (1 << v)) c += Vars::size(v);
  return c;
}

// The first column of `var` inside a block over var_mask.
template <class Vars>
DGCS_HD int col_of(int var_mask, int var) {
  int c = 0;
  for (int v = 0; v < var; ++v)
    if (var_mask & (1 << v)) c += Vars::size(v);
  return c;
}

// Writes f and J of every block consecutively: the layout of Problem::jacobian_structure.
// Usable on the device.
template <class T, class Vars>
struct ArraySink {
  T* f;
  T* J;  // nullptr: no Jacobian
  int row = 0, nnz = 0;
  DGCS_HD T* begin(int, int, int rows, int var_mask, T*& Jout) {
    T* out = f + row;
    row += rows;
    if (J) {
      const int n = rows * block_cols<Vars>(var_mask);
      Jout = J + nnz;
      for (int i = 0; i < n; ++i) Jout[i] = T(0);
      nnz += n;
    } else {
      Jout = nullptr;
    }
    return out;
  }
};

// Writes f and J in ArraySink's layout, but only of the blocks dealt to one lane of `lanes`
// (block b to lane b % lanes); for the others begin returns nullptr and the template skips them.
// Every lane counts every block, so row, nnz and nb end at the whole evaluation's totals on each
// lane, and the lanes together write every block once (the warp projector, kernels/src/
// projection_warp.cuh, evaluates one problem on 32 lanes this way). For its own blocks it also
// records the first row, rows and variable mask (brow, brows, bmask: b_cap entries, or nullptr).
// A template that emits more than the capacities (m_cap rows, nnz_cap values, b_cap blocks) sets
// `overflow` and gets nullptr for the blocks past them: nothing is written out of bounds.
template <class T, class Vars>
struct LaneSink {
  T* f;
  T* J;  // nullptr: no Jacobian
  int* brow = nullptr;
  int* brows = nullptr;
  int* bmask = nullptr;
  int m_cap = 0, nnz_cap = 0, b_cap = 0;
  int lane = 0, lanes = 1;
  int row = 0, nnz = 0, nb = 0;
  bool overflow = false;
  DGCS_HD T* begin(int, int, int rows, int var_mask, T*& Jout) {
    const int vals = rows * block_cols<Vars>(var_mask);
    const int b = nb++, r0 = row, j0 = nnz;
    row += rows;
    nnz += vals;
    Jout = nullptr;
    if (row > m_cap || nnz > nnz_cap || nb > b_cap) {
      overflow = true;
      return nullptr;
    }
    if (b % lanes != lane) return nullptr;
    if (brow) {
      brow[b] = r0;
      brows[b] = rows;
      bmask[b] = var_mask;
    }
    if (J) {
      Jout = J + j0;
      for (int i = 0; i < vals; ++i) Jout[i] = T(0);
    }
    return f + r0;
  }
};

// One block as a template emits it.
struct BlockEntry {
  int kind, index, rows, var_mask;
};

// Records the blocks of one evaluation (host only): what a Problem's layout is built from.
template <class Vars>
struct LayoutSink {
  std::vector<BlockEntry> entries;
  std::vector<double> f, J;
  double* begin(int kind, int index, int rows, int var_mask, double*& Jout) {
    entries.push_back({kind, index, rows, var_mask});
    f.assign(size_t(rows), 0.0);
    J.assign(size_t(rows * block_cols<Vars>(var_mask)), 0.0);
    Jout = J.data();
    return f.data();
  }
};

}  // namespace dgcs::blocks
