// What the physics rows of issue 12 cost Ipopt: the same Rand seeds projected onto each task's
// problem with its physics row families (full) and without them (the families below dropped by
// a bench-only wrapper, WithoutFamilies: the problem's other blocks, bounds and variables as
// they are). A plain program, not a Google Benchmark.
//   bench_physics_rows [--tasks "pick-place handover assembly"] [--scenes 5] [--seeds 32]
//                      [--workers 2] [--max-iter 150] [--difficulty hard|easy] [--csv OUT.csv]
// Scenes: task.sample_scene(s, difficulty), s = 1..scenes (what `dgcs scene new --seed s` draws);
// seeds: rand_seeds(problem, reference_point, 0, seeds), the same for both variants. Ipopt with
// max_iter as given and no time budget. For the runs without the rows it also counts how many of
// their feasible solutions violate the dropped rows (checked on the full problem).
//
// Dropped (the families that are separate blocks): self_collision and hand_above_table_plane
// (every task), collision_place_object (pick-place; handover had it before issue 12),
// collision_arms_pick (assembly). Not separable and so in both variants: the whole footprint in
// the goal (pick-place's place_in_goal rows replaced its centre rows), the object's corners in
// object_place_clear, and no z-closing grasps.
//
// Caveat on time: the wrapper evaluates the full problem and discards the dropped rows, so the
// time per projection without the rows includes their evaluation; its ms are an upper bound
// (the rows' cost in ms is understated). Iterations and success are exact.
#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "dgcs/error.h"
#include "dgcs/problem/problem.h"
#include "dgcs/projection/pool.h"
#include "dgcs/projection/seeders.h"
#include "dgcs/scenes/task.h"

namespace {

using namespace dgcs;

// `inner` without the blocks of the given families (bench only).
class WithoutFamilies final : public Problem {
 public:
  WithoutFamilies(const Problem& inner, const std::set<std::string>& drop) : inner_(inner) {
    variables_ = inner.variables();
    lower_ = inner.lower();
    upper_ = inner.upper();
    sampling_order_ = inner.sampling_order();
    for (const BlockInfo& b : inner.blocks()) {
      if (drop.count(b.family)) {
        ++dropped_;
        continue;
      }
      int mask = 0;
      for (int v : b.vars) mask |= 1 << v;
      add_block(b.family, b.name, b.type, b.rows, mask, b.unit, b.scale);
      kept_.push_back(&b);
    }
    finalize_layout();
    if (dropped_ == 0) throw Error("WithoutFamilies: none of the families to drop is in the " + inner.task() + " problem");
    f_.resize(size_t(inner.num_constraints()));
    jac_.resize(size_t(inner.jacobian_nnz()));
    ff_.resize(f_.size());
    jacf_.resize(jac_.size());
  }
  std::string task() const override { return inner_.task(); }
  int dropped() const { return dropped_; }
  void evaluate(const double* x, double* f, double* jac) const override { copy(x, f, jac, f_, jac_); }
  void evaluate(const float* x, float* f, float* jac) const override { copy(x, f, jac, ff_, jacf_); }

 private:
  template <class T>
  void copy(const T* x, T* f, T* jac, std::vector<T>& fi, std::vector<T>& ji) const {
    inner_.evaluate(x, fi.data(), jac ? ji.data() : nullptr);
    const auto& mine = blocks();
    for (size_t k = 0; k < kept_.size(); ++k) {
      const BlockInfo& in = *kept_[k];
      const BlockInfo& out = mine[k];
      std::copy(fi.begin() + in.row, fi.begin() + in.row + in.rows, f + out.row);
      if (jac)
        std::copy(ji.begin() + in.jac_offset, ji.begin() + in.jac_offset + in.rows * in.cols, jac + out.jac_offset);
    }
  }
  const Problem& inner_;
  std::vector<const BlockInfo*> kept_;
  int dropped_ = 0;
  mutable std::vector<double> f_, jac_;
  mutable std::vector<float> ff_, jacf_;
};

std::set<std::string> physics_families(const std::string& task) {
  std::set<std::string> s = {"self_collision", "hand_above_table_plane"};
  if (task == "pick-place") s.insert("collision_place_object");
  if (task == "assembly") s.insert("collision_arms_pick");
  return s;
}

int parse_int(const std::string& opt, const std::string& v, int lo) {
  char* end = nullptr;
  errno = 0;
  const long x = std::strtol(v.c_str(), &end, 10);
  if (v.empty() || *end || errno || x < lo || x > 1000000)
    throw Error(opt + " must be an integer >= " + std::to_string(lo) + ", got '" + v + "'");
  return int(x);
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

int run(int argc, char** argv) {
  std::string tasks = "pick-place handover assembly", csv, difficulty = "hard";
  int scenes = 5, seeds = 32, workers = 2, max_iter = 150;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw Error(a + " needs a value");
      return argv[++i];
    };
    if (a == "--tasks") tasks = value();
    else if (a == "--scenes") scenes = parse_int(a, value(), 1);
    else if (a == "--seeds") seeds = parse_int(a, value(), 1);
    else if (a == "--workers") workers = parse_int(a, value(), 0);
    else if (a == "--max-iter") max_iter = parse_int(a, value(), 1);
    else if (a == "--difficulty") difficulty = value();
    else if (a == "--csv") csv = value();
    else throw Error("unknown option '" + a + "' (see the comment at the top of bench/bench_physics_rows.cpp)");
  }
  const Difficulty diff = parse_difficulty(difficulty);
  ProjectionOptions opt;
  opt.max_iter = max_iter;
  opt.time_budget_ms = 0;
  PoolOptions pool;
  pool.workers = workers;
  std::ostringstream rows;
  rows << "task,scene,seed,variant,feasible,iterations,wall_ms,status,violates_dropped_rows\n";
  std::printf("| task | variant | rows (blocks) | feasible | median iterations | median ms | mean ms | feasible without that violate the rows |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  std::istringstream ts(tasks);
  for (std::string task; ts >> task;) {
    const TaskSpec& spec = task_spec(task);
    struct Acc {
      int feasible = 0, n = 0, violating = 0;
      std::vector<double> it, ms;
      long rows = 0, blocks = 0;
    } acc[2];
    for (int s = 1; s <= scenes; ++s) {
      const Scene scene = spec.sample_scene(std::uint64_t(s), diff);
      const auto full = spec.make_problem(scene);
      const WithoutFamilies without(*full, physics_families(task));
      const auto x0 = rand_seeds(*full, spec.reference_point(*full), 0, seeds);
      for (int variant = 0; variant < 2; ++variant) {
        const Problem& P = variant == 0 ? static_cast<const Problem&>(*full) : without;
        const auto res = project_all(P, x0, opt, pool);
        Acc& A = acc[variant];
        A.rows += P.num_constraints();
        A.blocks += long(P.blocks().size());
        for (int i = 0; i < seeds; ++i) {
          const ProjectionResult& r = res[size_t(i)];
          bool violates = false;
          if (variant == 1 && r.feasible) violates = !check_violation(*full, r.x.data()).feasible(opt.feasibility_tolerance);
          A.n += 1;
          A.feasible += r.feasible;
          A.violating += violates;
          A.it.push_back(r.iterations);
          A.ms.push_back(r.wall_ms);
          rows << task << ',' << s << ',' << i << ',' << (variant == 0 ? "with" : "without") << ',' << int(r.feasible)
               << ',' << r.iterations << ',' << r.wall_ms << ',' << r.status_name() << ',' << int(violates) << '\n';
        }
      }
      std::fprintf(stderr, "%s scene %d done\n", task.c_str(), s);
    }
    for (int variant = 0; variant < 2; ++variant) {
      const Acc& A = acc[variant];
      double sum = 0;
      for (double m : A.ms) sum += m;
      std::printf("| %s | %s | %.0f (%.0f) | %d/%d (%.1f %%) | %.0f | %.0f | %.0f | %s |\n", task.c_str(),
                  variant == 0 ? "with the rows" : "without", double(A.rows) / scenes, double(A.blocks) / scenes,
                  A.feasible, A.n, 100.0 * A.feasible / A.n, median(A.it), median(A.ms), sum / A.n,
                  variant == 0 ? "-" : (std::to_string(A.violating) + " of " + std::to_string(A.feasible)).c_str());
    }
    std::fflush(stdout);
  }
  if (!csv.empty()) {
    std::ofstream f(csv);
    if (!f) throw Error("cannot write " + csv);
    f << rows.str();
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_physics_rows: %s\n", e.what());
    return 1;
  }
}
