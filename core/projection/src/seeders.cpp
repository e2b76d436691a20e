// Rand and Rand Data seeders, and reading solutions back (seeders.h).
#include "dgcs/projection/seeders.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <nlohmann/json.hpp>

#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/io/npy.h"
#include "dgcs/math/philox.h"
#include "dgcs/robot/panda.h"

namespace dgcs {

std::vector<double> pick_place_reference(const PickPlaceProblem& problem) {
  const auto& P = problem.params();
  std::vector<double> x(pick_place::kNumX, 0.0);
  // p: the goal centre, upright on the table, the goal frame's orientation
  x[0] = P.X_WG.p.x;
  x[1] = P.X_WG.p.y;
  x[2] = P.table_top_z + P.object_half.z;
  const Quatd qg = to_quat(P.X_WG.R);
  x[3] = qg.w; x[4] = qg.x; x[5] = qg.y; x[6] = qg.z;
  // t: a top grasp on the object's z axis, 15 mm below its top
  const double hz = P.object_half.z;
  x[7] = 0;
  x[8] = 0;
  x[9] = hz > 0.015 ? hz - 0.015 : 0.0;
  if (P.graspable[1] || !P.graspable[0]) {
    // TCP x = -O_x, y = O_y, z = -O_z: a half turn about y
    x[10] = 0; x[11] = 0; x[12] = 1; x[13] = 0;
  } else {
    // TCP x = O_y, y = O_x, z = -O_z: a half turn about (1, 1, 0) / sqrt 2
    const double s = std::sqrt(0.5);
    x[10] = 0; x[11] = s; x[12] = s; x[13] = 0;
  }
  for (int i = 0; i < panda::kArmDof; ++i) x[14 + i] = x[21 + i] = panda::kReady[i];
  return x;
}

std::vector<std::vector<double>> rand_seeds(const Problem& problem, const std::vector<double>& ref, std::uint64_t seed,
                                            int n, const RandSeederOptions& o) {
  DGCS_CHECK(n >= 0, "rand_seeds: n must be >= 0");
  DGCS_CHECK(o.position_spread >= 0 && o.quat_spread >= 0 && o.joint_spread >= 0 && o.base_position_spread >= 0 &&
                 o.base_yaw_spread >= 0,
             "rand_seeds: spreads must be >= 0");
  const int dim = problem.num_variables();
  if (int(ref.size()) != dim)
    throw Error("rand_seeds: the reference has " + std::to_string(ref.size()) + " values, the problem " +
                std::to_string(dim) + " variables");
  // the spread of every component, from its variable's kind
  std::vector<double> spread(size_t(dim), 0.0);
  std::vector<int> quats;
  for (const VariableInfo& v : problem.variables()) {
    for (int c = 0; c < v.size; ++c) {
      double s;
      if (v.kind == "pose_wxyz") {
        s = c < 3 ? o.position_spread : o.quat_spread;
      } else if (v.kind == "joints") {
        s = o.joint_spread;
      } else if (v.kind == "base_se2") {
        s = c < 2 ? o.base_position_spread : o.base_yaw_spread;
      } else {
        throw Error("rand_seeds: variable '" + v.name + "' has kind '" + v.kind + "', which has no spread");
      }
      spread[size_t(v.offset + c)] = s;
    }
    if (v.kind == "pose_wxyz") quats.push_back(v.offset + 3);
  }
  const auto& lo = problem.lower();
  const auto& hi = problem.upper();
  std::vector<std::vector<double>> out(size_t(n), ref);
  for (int i = 0; i < n; ++i) {
    PhiloxStream rng(seed, std::uint64_t(i));
    std::vector<double>& x = out[size_t(i)];
    for (int k = 0; k < dim; ++k) x[size_t(k)] += spread[size_t(k)] * rng.normal();
    for (int off : quats) {  // normalize the quaternions (keep the reference's if degenerate)
      double s = 0;
      for (int c = 0; c < 4; ++c) s += x[size_t(off + c)] * x[size_t(off + c)];
      s = std::sqrt(s);
      for (int c = 0; c < 4; ++c) x[size_t(off + c)] = s > 1e-9 ? x[size_t(off + c)] / s : ref[size_t(off + c)];
    }
    for (int k = 0; k < dim; ++k) x[size_t(k)] = std::min(hi[size_t(k)], std::max(lo[size_t(k)], x[size_t(k)]));
  }
  return out;
}

std::vector<std::vector<double>> rand_seeds(const PickPlaceProblem& problem, std::uint64_t seed, int n,
                                            const RandSeederOptions& o) {
  return rand_seeds(problem, pick_place_reference(problem), seed, n, o);
}

std::vector<std::vector<double>> rand_data_seeds(const std::vector<std::vector<double>>& solutions, int dim,
                                                 std::uint64_t seed, int n) {
  if (solutions.empty()) throw Error("rand-data: the set of solutions is empty");
  DGCS_CHECK(n >= 0, "rand_data_seeds: n must be >= 0");
  for (size_t r = 0; r < solutions.size(); ++r)
    if (int(solutions[r].size()) != dim)
      throw Error("rand-data: solution " + std::to_string(r) + " has " + std::to_string(solutions[r].size()) +
                  " values, the problem has " + std::to_string(dim) + " variables");
  std::vector<std::vector<double>> out;
  out.reserve(size_t(n));
  for (int i = 0; i < n; ++i) {
    PhiloxStream rng(seed, std::uint64_t(i));
    out.push_back(solutions[rng.below(std::uint32_t(solutions.size()))]);
  }
  return out;
}

// --- .npz (zip) reading: the central directory, stored entries only
namespace {
std::uint32_t u32(const std::string& s, size_t at) {
  const unsigned char* p = reinterpret_cast<const unsigned char*>(s.data()) + at;
  return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 | std::uint32_t(p[3]) << 24;
}
std::uint16_t u16(const std::string& s, size_t at) {
  const unsigned char* p = reinterpret_cast<const unsigned char*>(s.data()) + at;
  return std::uint16_t(p[0] | p[1] << 8);
}
}  // namespace

const std::string* NpzFile::find(const std::string& name) const {
  for (size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return &npy_bytes[i];
  return nullptr;
}

NpzFile read_npz(const std::string& path) {
  const std::string z = read_file(path);
  auto bad = [&](const std::string& why) { return Error(path + ": not a readable .npz: " + why); };
  if (z.size() < 22) throw bad("too short");
  size_t eocd = std::string::npos;
  for (size_t i = z.size() - 22 + 1; i-- > 0 && z.size() - i <= 22 + 65535;)
    if (u32(z, i) == 0x06054b50u) { eocd = i; break; }
  if (eocd == std::string::npos) throw bad("no end of central directory");
  const size_t count = u16(z, eocd + 10);
  size_t cd = u32(z, eocd + 16);
  NpzFile out;
  for (size_t e = 0; e < count; ++e) {
    if (cd + 46 > z.size() || u32(z, cd) != 0x02014b50u) throw bad("broken central directory");
    const unsigned method = u16(z, cd + 10);
    const size_t csize = u32(z, cd + 20), usize = u32(z, cd + 24);
    const size_t nlen = u16(z, cd + 28), elen = u16(z, cd + 30), clen = u16(z, cd + 32);
    const size_t local = u32(z, cd + 42);
    if (cd + 46 + nlen > z.size()) throw bad("broken central directory");
    std::string name = z.substr(cd + 46, nlen);
    if (method != 0) throw bad("entry '" + name + "' is compressed (use numpy.savez, not savez_compressed)");
    if (csize == 0xffffffffu || local == 0xffffffffu) throw bad("zip64 is not supported");
    if (local + 30 > z.size() || u32(z, local) != 0x04034b50u) throw bad("broken local header of '" + name + "'");
    const size_t data = local + 30 + u16(z, local + 26) + u16(z, local + 28);
    if (data + usize > z.size() || csize != usize) throw bad("entry '" + name + "' runs past the end");
    if (name.size() > 4 && name.compare(name.size() - 4, 4, ".npy") == 0) name.resize(name.size() - 4);
    out.names.push_back(name);
    out.npy_bytes.push_back(z.substr(data, usize));
    cd += 46 + nlen + elen + clen;
  }
  return out;
}

std::vector<std::vector<double>> load_solutions(const std::string& path) {
  std::vector<std::vector<double>> rows;
  const bool is_json = path.size() >= 5 && path.compare(path.size() - 5, 5, ".json") == 0;
  if (is_json) {
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(read_file(path));
    } catch (const nlohmann::json::exception& e) {
      throw Error(path + ": not valid JSON: " + e.what());
    }
    if (!j.is_array()) throw Error(path + ": expected a list of solutions (lists of numbers)");
    for (size_t r = 0; r < j.size(); ++r) {
      if (!j[r].is_array()) throw Error(path + ": solution " + std::to_string(r) + " is not a list");
      std::vector<double> x;
      for (const auto& v : j[r]) {
        if (!v.is_number() || !std::isfinite(v.get<double>()))
          throw Error(path + ": solution " + std::to_string(r) + " holds a non-number");
        x.push_back(v.get<double>());
      }
      rows.push_back(std::move(x));
    }
  } else {
    const NpzFile f = read_npz(path);
    const std::string* xb = f.find("x");
    const std::string* fb = f.find("feasible");
    if (!xb) throw Error(path + ": no entry 'x' (expected the output of `dgcs solve`)");
    const NpyArray xa = decode_npy(*xb);
    if (xa.dtype != NpyDtype::kFloat64 || xa.shape.size() != 2) throw Error(path + ": 'x' must be float64 of shape (N, n)");
    const std::vector<double> xv = xa.values<double>();
    std::vector<std::uint8_t> feas(xa.shape[0], 1);
    if (fb) {
      const NpyArray fa = decode_npy(*fb);
      if (fa.dtype != NpyDtype::kUInt8 || fa.shape.size() != 1 || fa.shape[0] != xa.shape[0])
        throw Error(path + ": 'feasible' must be uint8 of shape (N,)");
      feas = fa.values<std::uint8_t>();
    }
    const size_t n = xa.shape[1];
    for (size_t r = 0; r < xa.shape[0]; ++r)
      if (feas[r]) rows.emplace_back(xv.begin() + long(r * n), xv.begin() + long((r + 1) * n));
  }
  if (rows.empty()) throw Error(path + ": holds no (feasible) solution");
  return rows;
}

}  // namespace dgcs
