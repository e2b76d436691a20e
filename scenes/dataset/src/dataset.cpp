// Dataset generation, resume, verification and inspection (docs/dataset-format.md).
#include "dgcs/dataset/dataset.h"

#include <poll.h>
#include <sys/mman.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "dgcs/dataset/sha256.h"
#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/io/npy.h"
#include "dgcs/io/scene_json.h"
#include "dgcs/math/philox.h"
#include "dgcs/projection/batched.h"
#include "dgcs/projection/pool.h"
#include "dgcs/projection/seeders.h"
#include "dgcs/scenes/task.h"
#include "dgcs/scenes/tasks.h"
#include "dgcs/scenes/tau.h"
#include "dataset_internal.h"

#ifndef DGCS_DATASET_VERSION
#define DGCS_DATASET_VERSION "unknown"
#endif

namespace dgcs {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

// 2: each instance's round-robin over its modes starts at a mode drawn from the scene seed
// (version 1 started every instance at modes[0]: a K = 1 dataset aimed at few modes).
// 3: the spec records the scene preset (`difficulty`); scenes.json holds scene-format version 2.
// 4: the problems of issue 12 (the physics rows, the mobile bases' box, Handover's whole footprint
// in the goal) and the re-tuned `hard` Handover preset: a `hard` scene seed gives another scene
// than under version 3 (the preset and the solvability check changed), and a version-3 dataset's
// solutions were found under the rows of then. The files' layout is version 3's.
// 5: grasp_on_face holds the whole (turned) finger pad, not the TCP point, and the mode seeders
// place the TCP for it: the solvability check and the seeds differ, and a version-4 dataset's
// solutions may hang up to 3.3 mm of a pad over a face's edge; Assembly's `hard` preset re-tuned
// (obstacle_0/1 closer and taller), so its `hard` seeds give other scenes. The layout is version 3's.
// 6: Handover's `hard` preset re-tuned against a 600-solution pool (obstacle_0/1 closer and at
// least 0.15 m tall, obstacle_2 at least 0.35 m tall and 0.10 m wide): its `hard` seeds give other
// scenes. The layout is version 3's.
constexpr int kFormatVersion = 6;
constexpr std::uint64_t kAttemptStreamBase = 0xDA7A5E7000000000ull;  // attempt j: stream base + j
constexpr std::uint64_t kModeStartStream = 0xDA7A5E6F00000000ull;    // the round-robin's first mode
const char* kDataFiles[] = {"scenes.json", "tau.npy", "solutions.npz", "stats.json"};

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Seeds, codes, paths

std::uint64_t dataset_scene_seed(const DatasetSpec& spec, const std::string& split, long long i) {
  DGCS_CHECK(i >= 0 && i < (1ll << 31), "instance index out of range");
  const std::uint64_t base = spec.seed << 32;
  return base + (split == "test" ? (1ull << 31) : 0ull) + std::uint64_t(i);
}

void require_dataset_projector(const std::string& name) {
  if (name != "gpu") require_cpu_projector(name);
}

long long dataset_attempt_cap(const DatasetSpec& spec, const std::string& split) {
  const long long k = split == "test" ? spec.test_solutions : spec.solutions;
  if (spec.max_attempts > 0) return spec.max_attempts;
  // automatic: 4 K + 16; twice that for the batched projector, whose success per attempt on the
  // sequence's seeds is about half Ipopt's (docs/dataset-format.md)
  return spec.projector == "batched" || spec.projector == "gpu" ? 8 * k + 32 : 4 * k + 16;
}

namespace dataset_detail {

std::string shard_base(const std::string& dir, const std::string& split, int shard) {
  char name[64];
  std::snprintf(name, sizeof name, "shard-%05d", shard);
  return (fs::path(dir) / split / name).string();
}

json spec_json(const DatasetSpec& s) {
  json j = {{"task", s.task},
          {"problems", s.problems},
          {"solutions", s.solutions},
          {"test_problems", s.test_problems},
          {"test_solutions", s.test_solutions},
          {"seed", s.seed},
          {"shard_size", s.shard_size},
          {"max_attempts", s.max_attempts},
          {"max_iter", s.max_iter},
          {"difficulty", s.difficulty}};
  if (s.projector != "ipopt") j["projector"] = s.projector;  // absent: ipopt (datasets from before the option)
  return j;
}

DatasetSpec spec_from_json(const json& j) {
  DatasetSpec s;
  s.task = j.at("task").get<std::string>();
  s.problems = j.at("problems").get<long long>();
  s.solutions = j.at("solutions").get<long long>();
  s.test_problems = j.at("test_problems").get<long long>();
  s.test_solutions = j.at("test_solutions").get<long long>();
  s.seed = j.at("seed").get<std::uint64_t>();
  s.shard_size = j.at("shard_size").get<int>();
  s.max_attempts = j.at("max_attempts").get<long long>();
  s.max_iter = j.at("max_iter").get<int>();
  s.difficulty = j.value("difficulty", std::string("easy"));  // version 2: made by the easy distribution
  s.projector = j.value("projector", std::string("ipopt"));
  return s;
}

std::vector<ShardId> all_shards(const DatasetSpec& spec) {
  std::vector<ShardId> out;
  for (const std::string split : {"train", "test"}) {
    const long long n = split == "train" ? spec.problems : spec.test_problems;
    for (long long first = 0, k = 0; first < n; first += spec.shard_size, ++k)
      out.push_back({split, int(k), first, std::min<long long>(spec.shard_size, n - first)});
  }
  return out;
}

// The spec's projector on one batch of seeds (batched.h project_with: the Ipopt pool, the batched
// projector on max(1, pool.workers) threads, or both). *stats: the Ipopt pool's crashed and
// watchdog-killed solves, of "ipopt" and of the hybrid's second half (zero for "batched").
std::vector<ProjectionResult> project_attempts(const DatasetSpec& spec, const Problem& problem,
                                               const std::vector<std::vector<double>>& seeds, const ProjectionOptions& opt,
                                               const PoolOptions& pool, PoolStats* stats) {
  return project_with(spec.projector, problem, seeds, opt, pool, stats);
}

ProjectionOptions projection_options(const DatasetSpec& spec) {
  ProjectionOptions o;
  o.time_budget_ms = 0;  // no wall-clock cut: results reproducible (pool.h)
  o.max_iter = spec.max_iter;
  return o;
}

}  // namespace dataset_detail

using namespace dataset_detail;

// ---------------------------------------------------------------------------------------------
// One instance

namespace {

json variable_layout(const TaskSpec& task, const Problem& problem) {
  json vars = json::array();
  for (const auto& v : problem.variables())
    vars.push_back({{"name", v.name}, {"kind", v.kind}, {"meaning", v.meaning}, {"offset", v.offset}, {"size", v.size}});
  json labels = json::array();
  for (int c = 0; c < task.num_mode_codes(); ++c) labels.push_back(task.mode_label(c));
  return {{"task", problem.task()}, {"n", problem.num_variables()}, {"variables", vars}, {"mode_labels", labels}};
}

struct InstanceOut {
  Scene scene;
  std::vector<double> x;  // n_sol x dim
  std::vector<std::int32_t> mode, seed_mode, attempt;
  std::vector<double> violation;
  long long attempts = 0, projected = 0;  // attempts used; projected incl. dropped ones
  double wall_ms = 0, seed_ms = 0, projection_ms = 0, solve_ms_sum = 0;
  int crashed = 0, watchdog_killed = 0, n_modes = 0;
  json layout;
};

// One instance's attempts: its scene, problem and mode round-robin, the seeds of attempts
// next .. next + batch - 1 (`draw`), and the results of a batch taken in attempt order until K
// are feasible (`take`). Attempts are numbered and seeded by index, so the solutions depend only
// on the projector's result per seed, never on how the attempts are batched (make_instance: one
// instance at a time; make_instances_in_rounds: a shard's instances together).
struct InstanceAttempts {
  const DatasetSpec& spec;
  const TaskSpec& task;
  InstanceOut out;
  std::uint64_t scene_seed = 0;
  std::unique_ptr<Problem> problem;
  std::vector<int> modes;
  long long mode_start = 0, want = 0, cap = 0, found = 0, next = 0;

  // scene: the instance's scene when already sampled (sample_scenes), else sampled here
  InstanceAttempts(const DatasetSpec& sp, const std::string& split, long long i, const Scene* scene = nullptr)
      : spec(sp), task(task_spec(sp.task)), scene_seed(dataset_scene_seed(sp, split, i)) {
    out.scene = scene ? *scene : task.sample_scene(scene_seed, parse_difficulty(spec.difficulty));
    problem = task.make_problem(out.scene);
    out.layout = variable_layout(task, *problem);
    modes = task.modes(*problem);
    if (modes.empty()) throw Error("instance " + std::to_string(i) + " of " + split + ": the object admits no grasp mode");
    out.n_modes = int(modes.size());
    // Where this instance's round-robin starts: instances with few solutions (K = 1) still spread
    // over every mode the distribution admits.
    mode_start = (long long)PhiloxStream(scene_seed, kModeStartStream).below(std::uint32_t(modes.size()));
    want = split == "test" ? spec.test_solutions : spec.solutions;
    cap = dataset_attempt_cap(spec, split);
  }
  bool finished() const { return found >= want || next >= cap; }
  // Batch size: enough for the missing solutions at the rate seen so far, a multiple of `lanes`,
  // at most 64 lanes' worth. Only waste depends on it, never the result.
  long long batch_size(int lanes) const {
    const double rate = next > 0 ? std::max(0.2, double(found) / double(next)) : 0.8;
    long long batch = (long long)std::ceil(double(want - found) / rate);
    batch = ((std::max<long long>(batch, lanes) + lanes - 1) / lanes) * lanes;
    batch = std::min(batch, cap - next);
    return std::min<long long>(batch, 64ll * lanes);
  }
  // The seeds of the next `batch` attempts (appended), their modes into seed_modes.
  void draw(long long batch, std::vector<std::vector<double>>& seeds, std::vector<int>& seed_modes) {
    const auto ts = Clock::now();
    for (long long b = 0; b < batch; ++b) {
      const long long j = next + b;
      const int m = modes[size_t((j + mode_start) % (long long)modes.size())];
      seed_modes.push_back(m);
      PhiloxStream rng(scene_seed, kAttemptStreamBase + std::uint64_t(j));
      seeds.push_back(task.mode_seed(*problem, m, rng));
    }
    out.seed_ms += ms_since(ts);
  }
  // The results of the attempts next .. next + batch - 1 (results[0 .. batch)); returns the
  // solutions found.
  long long take(const ProjectionResult* results, const int* seed_modes, long long batch) {
    const int dim = problem->num_variables();
    out.projected += batch;
    const long long found_before = found;
    for (long long b = 0; b < batch; ++b) out.solve_ms_sum += results[b].wall_ms;
    for (long long b = 0; b < batch && found < want; ++b) {
      const auto& r = results[b];
      out.attempts = next + b + 1;
      if (!r.feasible || int(r.x.size()) != dim) continue;
      out.x.insert(out.x.end(), r.x.begin(), r.x.end());
      out.mode.push_back(task.classify_mode(*problem, r.x.data()));
      out.seed_mode.push_back(seed_modes[b]);
      out.attempt.push_back(std::int32_t(next + b));
      out.violation.push_back(r.max_violation);
      ++found;
    }
    next += batch;
    return found - found_before;
  }
};

// pool_workers 0: every solve in this process. in_child: this is a child of make_instances, and a
// solve running past the watchdog ends it by SIGALRM (the parent then redoes the instance through
// the pool, whose watchdog handles that seed).
InstanceOut make_instance(const DatasetSpec& spec, const DatasetRun& run, const std::string& split, long long i,
                          int pool_workers, bool in_child = false, LiveSlot* live = nullptr,
                          const std::function<void()>& tick = {}) {
  const auto t0 = Clock::now();
  InstanceAttempts in(spec, split, i);
  const ProjectionOptions opt = projection_options(spec);
  PoolOptions pool;
  pool.workers = pool_workers;
  pool.watchdog_ms = run.watchdog_ms > 0 ? run.watchdog_ms : -1;
  const int lanes = std::max(1, pool.workers);
  while (!in.finished()) {
    // one solve at a time: nothing to gain from a batch, so no attempt wasted
    const long long batch = lanes == 1 ? 1 : in.batch_size(lanes);
    std::vector<std::vector<double>> seeds;
    std::vector<int> seed_modes;
    in.draw(batch, seeds, seed_modes);
    const auto tp = Clock::now();
    PoolStats st;
    const unsigned alarm_s = in_child && run.watchdog_ms > 0 ? unsigned(std::ceil(run.watchdog_ms / 1000.0 * double(batch))) : 0;
    if (alarm_s) ::alarm(alarm_s);
    const auto results = project_attempts(spec, *in.problem, seeds, opt, pool, &st);
    if (alarm_s) ::alarm(0);
    if ((long long)results.size() != batch)
      throw Error("dataset: the projector returned " + std::to_string(results.size()) + " results for " +
                  std::to_string(batch) + " seeds");
    in.out.projection_ms += ms_since(tp);
    in.out.crashed += st.crashed;
    in.out.watchdog_killed += st.watchdog_killed;
    const long long got = in.take(results.data(), seed_modes.data(), batch);
    if (live) {  // progress from inside the instance (the parent reads the slot)
      __atomic_add_fetch(&live->projections, batch, __ATOMIC_RELAXED);
      __atomic_add_fetch(&live->solutions, got, __ATOMIC_RELAXED);
    }
    if (tick) tick();
  }
  in.out.wall_ms = ms_since(t0);
  return std::move(in.out);
}

void write_all(int fd, const std::string& b);

// A child process that runs write(fd) on the write end of a pipe and exits (status 0, or 3 when
// write threw); returns its pid and the read end. Flush stdio before the first call.
std::pair<pid_t, int> fork_writer(const std::function<void(int fd)>& write) {
  int fds[2];
  if (::pipe(fds) != 0) throw Error(std::string("pipe: ") + std::strerror(errno));
  const pid_t pid = ::fork();
  if (pid < 0) throw Error(std::string("fork: ") + std::strerror(errno));
  if (pid == 0) {
    ::close(fds[0]);
    int code = 0;
    try {
      write(fds[1]);
    } catch (...) {
      code = 3;
    }
    ::_exit(code);
  }
  ::close(fds[1]);
  return {pid, fds[0]};
}

// The scenes of instances [first, first + count) of `split`, sampled in up to `workers` child
// processes at once (the `hard` preset's solvability check runs the dataset sequence with Ipopt in
// process, one solve at a time per process: ~1 s an instance), child w taking the instances
// w, w + workers, ... and writing each scene's JSON (length-prefixed) to its pipe. What a child
// did not deliver (it died) is sampled here. The same scenes as sampling them in order here.
std::vector<Scene> sample_scenes(const DatasetSpec& spec, const std::string& split, long long first, long long count,
                                 int workers) {
  const TaskSpec& task = task_spec(spec.task);
  const Difficulty difficulty = parse_difficulty(spec.difficulty);
  std::vector<Scene> out(static_cast<size_t>(count));
  std::vector<char> have(static_cast<size_t>(count), 0);
  workers = int(std::min<long long>(std::max(1, workers), count));
  if (workers > 1) {
    struct Child { pid_t pid; int fd; std::string bytes; };
    std::vector<Child> kids;
    std::fflush(stdout);
    std::fflush(stderr);
    for (int w = 0; w < workers; ++w) {
      const auto [pid, fd] = fork_writer([&](int out) {
        for (long long k = w; k < count; k += workers) {
          const std::string j = scene_to_json(task.sample_scene(dataset_scene_seed(spec, split, first + k), difficulty));
          std::string rec;
          const long long len = (long long)j.size();
          rec.append(reinterpret_cast<const char*>(&k), sizeof k).append(reinterpret_cast<const char*>(&len), sizeof len);
          write_all(out, rec + j);
        }
      });
      kids.push_back({pid, fd, {}});
    }
    // every pipe read as it fills, to its end (a child whose pipe is full waits for us)
    std::vector<char> open(kids.size(), 1);
    for (size_t left = kids.size(); left > 0;) {
      std::vector<pollfd> pfd;
      std::vector<size_t> which;
      for (size_t c = 0; c < kids.size(); ++c)
        if (open[c]) pfd.push_back({kids[c].fd, POLLIN, 0}), which.push_back(c);
      if (::poll(pfd.data(), nfds_t(pfd.size()), -1) < 0) {
        if (errno == EINTR) continue;
        throw Error("poll failed");
      }
      for (size_t i = 0; i < pfd.size(); ++i) {
        if (!(pfd[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
        Child& c = kids[which[i]];
        char buf[1 << 16];
        const ssize_t r = ::read(c.fd, buf, sizeof buf);
        if (r > 0) {
          c.bytes.append(buf, size_t(r));
          continue;
        }
        if (r < 0 && errno == EINTR) continue;
        ::close(c.fd);
        open[which[i]] = 0;
        --left;
      }
    }
    for (auto& c : kids) {
      int st = 0;
      ::waitpid(c.pid, &st, 0);
      for (size_t at = 0; at + 2 * sizeof(long long) <= c.bytes.size();) {  // complete records only
        long long k = 0, len = 0;
        std::memcpy(&k, c.bytes.data() + at, sizeof k);
        std::memcpy(&len, c.bytes.data() + at + sizeof k, sizeof len);
        at += 2 * sizeof(long long);
        if (k < 0 || k >= count || len < 0 || at + size_t(len) > c.bytes.size()) break;
        out[size_t(k)] = parse_scene_json(c.bytes.substr(at, size_t(len)));  // exactly the child's (round-trips)
        have[size_t(k)] = 1;
        at += size_t(len);
      }
    }
  }
  for (long long k = 0; k < count; ++k)
    if (!have[size_t(k)]) out[size_t(k)] = task.sample_scene(dataset_scene_seed(spec, split, first + k), difficulty);
  return out;
}

// The instances [first, first + count) of `split` together, in rounds: each round draws the next
// attempts of every unfinished instance (InstanceAttempts::batch_size with `lanes` 8) and projects
// them all in one call of `project` (seed i onto instance[i]'s problem), so a GPU projector gets
// thousands of seeds at once. The same solutions as make_instance with the same projector (the
// attempts are taken in index order); `done` is called as each instance finishes.
std::vector<InstanceOut> make_instances_in_rounds(const DatasetSpec& spec, const std::string& split, long long first,
                                                  long long count, const ManyInstanceProjector& project, int workers,
                                                  Progress* progress, const std::function<void(const InstanceOut&)>& done) {
  const auto t0 = Clock::now();
  const std::vector<Scene> scenes = sample_scenes(spec, split, first, count, workers);
  std::vector<std::unique_ptr<InstanceAttempts>> in;
  for (long long k = 0; k < count; ++k)
    in.push_back(std::make_unique<InstanceAttempts>(spec, split, first + k, &scenes[size_t(k)]));
  std::vector<const Problem*> problems;
  for (const auto& a : in) problems.push_back(a->problem.get());
  std::vector<char> reported(static_cast<size_t>(count), 0);
  long long live_p = 0, live_s = 0;
  for (;;) {
    std::vector<std::vector<double>> seeds;
    std::vector<int> seed_modes, instance;
    std::vector<long long> begin(static_cast<size_t>(count), 0), size(static_cast<size_t>(count), 0);
    for (long long k = 0; k < count; ++k) {
      InstanceAttempts& a = *in[size_t(k)];
      if (a.finished()) continue;
      begin[size_t(k)] = (long long)seeds.size();
      size[size_t(k)] = a.batch_size(8);
      a.draw(size[size_t(k)], seeds, seed_modes);
      instance.insert(instance.end(), size_t(size[size_t(k)]), int(k));
    }
    if (seeds.empty()) break;
    const auto tp = Clock::now();
    const std::vector<ProjectionResult> results = project(problems, instance, seeds);
    if (results.size() != seeds.size())
      throw Error("dataset: the projector returned " + std::to_string(results.size()) + " results for " +
                  std::to_string(seeds.size()) + " seeds");
    const double ms = ms_since(tp);
    for (long long k = 0; k < count; ++k) {
      if (!size[size_t(k)]) continue;
      InstanceAttempts& a = *in[size_t(k)];
      a.out.projection_ms += ms * double(size[size_t(k)]) / double(seeds.size());  // the call's time, shared by seeds
      live_s += a.take(results.data() + begin[size_t(k)], seed_modes.data() + begin[size_t(k)], size[size_t(k)]);
    }
    live_p += (long long)seeds.size();
    for (long long k = 0; k < count; ++k) {
      InstanceAttempts& a = *in[size_t(k)];
      if (!a.finished() || reported[size_t(k)]) continue;
      reported[size_t(k)] = 1;
      a.out.wall_ms = ms_since(t0);
      live_p -= a.out.projected;
      live_s -= (long long)a.out.mode.size();
      if (progress) progress->instance_done((long long)a.out.mode.size(), a.out.attempts, a.out.projected, a.want);
      done(a.out);
    }
    if (progress) progress->tick(live_p, live_s);
  }
  std::vector<InstanceOut> out;
  for (auto& a : in) out.push_back(std::move(a->out));
  return out;
}

// --- instance-parallel mode: one child process per instance (serial, in-process projection),
// up to `workers` at once; the child sends its InstanceOut (all but the scene and the layout,
// which the parent recomputes) through a pipe. A child that dies is redone in the parent with the
// crash-isolating pool (1 worker): the same result, as pool results equal serial ones (pool.h).

template <class T> void put_pod(std::string& b, const T& v) { b.append(reinterpret_cast<const char*>(&v), sizeof v); }
template <class T> void put_vec(std::string& b, const std::vector<T>& v) {
  put_pod(b, std::uint64_t(v.size()));
  b.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}
template <class T> bool get_pod(const std::string& b, size_t& at, T* v) {
  if (at + sizeof(T) > b.size()) return false;
  std::memcpy(v, b.data() + at, sizeof(T));
  at += sizeof(T);
  return true;
}
template <class T> bool get_vec(const std::string& b, size_t& at, std::vector<T>* v) {
  std::uint64_t n;
  if (!get_pod(b, at, &n) || n > (b.size() - at) / sizeof(T)) return false;
  v->resize(size_t(n));
  std::memcpy(v->data(), b.data() + at, size_t(n) * sizeof(T));
  at += size_t(n) * sizeof(T);
  return true;
}

std::string encode_instance(const InstanceOut& o) {
  std::string b;
  put_vec(b, o.x); put_vec(b, o.mode); put_vec(b, o.seed_mode); put_vec(b, o.attempt); put_vec(b, o.violation);
  put_pod(b, o.attempts); put_pod(b, o.projected); put_pod(b, o.wall_ms); put_pod(b, o.seed_ms);
  put_pod(b, o.projection_ms); put_pod(b, o.solve_ms_sum); put_pod(b, o.crashed); put_pod(b, o.watchdog_killed);
  put_pod(b, o.n_modes);
  const std::string scene = scene_to_json(o.scene);  // the parent need not draw it again
  put_vec(b, std::vector<char>(scene.begin(), scene.end()));
  put_pod(b, std::uint32_t(0xDA7A0D0E));
  return b;
}

bool decode_instance(const std::string& b, InstanceOut* o, std::string* scene) {
  size_t at = 0;
  std::uint32_t end = 0;
  std::vector<char> text;
  const bool ok = get_vec(b, at, &o->x) && get_vec(b, at, &o->mode) && get_vec(b, at, &o->seed_mode) &&
         get_vec(b, at, &o->attempt) && get_vec(b, at, &o->violation) && get_pod(b, at, &o->attempts) &&
         get_pod(b, at, &o->projected) && get_pod(b, at, &o->wall_ms) && get_pod(b, at, &o->seed_ms) &&
         get_pod(b, at, &o->projection_ms) && get_pod(b, at, &o->solve_ms_sum) && get_pod(b, at, &o->crashed) &&
         get_pod(b, at, &o->watchdog_killed) && get_pod(b, at, &o->n_modes) && get_vec(b, at, &text) &&
         get_pod(b, at, &end) && end == 0xDA7A0D0E && at == b.size();
  scene->assign(text.begin(), text.end());
  return ok;
}

void write_all(int fd, const std::string& b) {
  size_t at = 0;
  while (at < b.size()) {
    const ssize_t w = ::write(fd, b.data() + at, b.size() - at);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return;
    at += size_t(w);
  }
}

// Shared-memory live slots (one per running instance process, slot 0 also for the serial runs):
// the children add their projections as they go, the parent sums them for the progress lines.
class LiveSlots {
 public:
  explicit LiveSlots(int n) : n_(std::max(1, n)) {
    void* p = ::mmap(nullptr, sizeof(LiveSlot) * size_t(n_), PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) throw Error(std::string("mmap: ") + std::strerror(errno));
    slots_ = static_cast<LiveSlot*>(p);
    for (int i = 0; i < n_; ++i) slots_[i] = {0, 0};
  }
  ~LiveSlots() { ::munmap(slots_, sizeof(LiveSlot) * size_t(n_)); }
  LiveSlots(const LiveSlots&) = delete;
  LiveSlots& operator=(const LiveSlots&) = delete;
  LiveSlot* slot(int i) { return &slots_[i]; }
  void clear(int i) {
    __atomic_store_n(&slots_[i].projections, 0, __ATOMIC_RELAXED);
    __atomic_store_n(&slots_[i].solutions, 0, __ATOMIC_RELAXED);
  }
  void tick(Progress* progress) const {
    if (!progress) return;
    long long p = 0, s = 0;
    for (int i = 0; i < n_; ++i) {
      p += __atomic_load_n(&slots_[i].projections, __ATOMIC_RELAXED);
      s += __atomic_load_n(&slots_[i].solutions, __ATOMIC_RELAXED);
    }
    progress->tick(p, s);
  }

 private:
  int n_;
  LiveSlot* slots_ = nullptr;
};

// The instances [first, first + count) of `split`, in order; `done` is called as each finishes
// (before it, progress->instance_done), progress->tick while they run.
// The CPU batched projector (the dataset's "batched", default options) as a ManyInstanceProjector:
// seeds dealt to `threads` threads one at a time (each seed's result does not depend on the batch).
ManyInstanceProjector cpu_batched_many(int threads) {
  return [threads](const std::vector<const Problem*>& problems, const std::vector<int>& instance,
                   const std::vector<std::vector<double>>& seeds) {
    std::vector<ProjectionResult> out(seeds.size());
    std::atomic<size_t> next{0};
    std::vector<std::string> errors(static_cast<size_t>(std::max(1, threads)));
    auto work = [&](int t) {
      try {
        for (size_t i; (i = next.fetch_add(1)) < seeds.size();) {
          const auto t0 = Clock::now();
          out[i] = project_batched(*problems.at(size_t(instance.at(i))), {seeds[i]}, BatchedOptions{}).at(0);
          out[i].wall_ms = ms_since(t0);
        }
      } catch (const std::exception& e) {
        errors[size_t(t)] = e.what();
        next = seeds.size();
      }
    };
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(work, t);
    work(0);
    for (auto& th : pool) th.join();
    for (const auto& e : errors)
      if (!e.empty()) throw Error("dataset: batched projection: " + e);
    return out;
  };
}

std::vector<InstanceOut> make_instances(const DatasetSpec& spec, const DatasetRun& run, const std::string& split,
                                        long long first, long long count, Progress* progress,
                                        const std::function<void(const InstanceOut&)>& done) {
  const int workers = run.workers < 0 ? online_cpus() : run.workers;
  if (spec.projector == "gpu")
    return make_instances_in_rounds(spec, split, first, count, run.gpu_projector, workers, progress, done);
  if (run.shard_rounds)
    return make_instances_in_rounds(spec, split, first, count, cpu_batched_many(std::max(1, workers)), workers, progress,
                                    done);
  std::vector<InstanceOut> out(static_cast<size_t>(count));
  LiveSlots live(workers + 1);
  const long long want = split == "test" ? spec.test_solutions : spec.solutions;
  auto finish = [&](long long k, int slot) {
    live.clear(slot);
    const InstanceOut& o = out[size_t(k)];
    if (progress) progress->instance_done((long long)o.mode.size(), o.attempts, o.projected, want);
    done(o);
  };
  // workers == 0: in this process, no crash isolation. Fewer instances than workers: one instance
  // after the other, each over the pool's `workers` processes. Otherwise one child per instance.
  if (workers == 0 || count < workers) {
    for (long long k = 0; k < count; ++k) {
      out[size_t(k)] = make_instance(spec, run, split, first + k, workers, false, live.slot(0), [&] { live.tick(progress); });
      finish(k, 0);
    }
    return out;
  }
  struct Child { pid_t pid; int fd; long long k; std::string bytes; int slot; };
  std::vector<Child> running;
  std::vector<int> free_slots;
  for (int i = workers; i >= 1; --i) free_slots.push_back(i);
  std::vector<long long> redo;
  long long next = 0;
  std::fflush(stdout);
  std::fflush(stderr);
  while (next < count || !running.empty()) {
    while (next < count && int(running.size()) < workers) {
      const int slot = free_slots.back();
      free_slots.pop_back();
      live.clear(slot);
      const auto [pid, fd] = fork_writer([&](int out) {
        ::signal(SIGALRM, SIG_DFL);
        // Test hook: the child of train instance N dies as a crashing solve would.
        if (const char* c = std::getenv("DGCS_DATASET_TEST_CRASH"))
          if (split == "train" && std::atoll(c) == first + next) ::raise(SIGSEGV);
        write_all(out, encode_instance(make_instance(spec, run, split, first + next, 0, true, live.slot(slot))));
      });
      running.push_back({pid, fd, next, {}, slot});
      ++next;
    }
    std::vector<pollfd> pfd;
    for (const auto& c : running) pfd.push_back({c.fd, POLLIN, 0});
    // a timeout, so that the progress line goes on while every child is inside a long instance
    const int polled = ::poll(pfd.data(), nfds_t(pfd.size()), progress ? 250 : -1);
    if (polled < 0 && errno != EINTR) throw Error("poll failed");
    live.tick(progress);
    if (polled <= 0) continue;
    for (size_t c = running.size(); c-- > 0;) {
      if (!(pfd[c].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      char buf[1 << 16];
      const ssize_t r = ::read(running[c].fd, buf, sizeof buf);
      if (r > 0) {
        running[c].bytes.append(buf, size_t(r));
        continue;
      }
      if (r < 0 && errno == EINTR) continue;
      ::close(running[c].fd);
      int st = 0;
      ::waitpid(running[c].pid, &st, 0);
      const long long k = running[c].k;
      const int slot = running[c].slot;
      InstanceOut& o = out[size_t(k)];
      std::string scene_text;
      if (WIFEXITED(st) && WEXITSTATUS(st) == 0 && decode_instance(running[c].bytes, &o, &scene_text)) {
        const TaskSpec& task = task_spec(spec.task);
        o.scene = parse_scene_json(scene_text);  // the child's scene, exactly (scene_to_json round-trips)
        o.layout = variable_layout(task, *task.make_problem(o.scene));
        finish(k, slot);
      } else {
        live.clear(slot);
        redo.push_back(k);  // died (a crash in a solve?): redone below with crash isolation
        std::fprintf(stderr, "dgcs dataset: instance %lld of %s: its process %s; redoing it through the crash-isolating pool\n",
                     first + k, split.c_str(),
                     WIFSIGNALED(st) ? ("died of signal " + std::to_string(WTERMSIG(st))).c_str()
                                     : ("exited with status " + std::to_string(WEXITSTATUS(st))).c_str());
      }
      free_slots.push_back(slot);
      running.erase(running.begin() + std::ptrdiff_t(c));
    }
  }
  for (long long k : redo) {
    out[size_t(k)] = make_instance(spec, run, split, first + k, 1, false, live.slot(0), [&] { live.tick(progress); });
    ++out[size_t(k)].crashed;
    finish(k, 0);
  }
  return out;
}

void put_u8(std::vector<NpzEntry>& e, const std::string& name, const std::string& s) {
  e.push_back({name, NpyDtype::kUInt8, {s.size()}, s.data()});
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// One shard

namespace dataset_detail {

json make_shard(const DatasetSpec& spec, const DatasetRun& run, const ShardId& id, Progress* progress) {
  const auto t0 = Clock::now();
  const std::string base = shard_base(run.out, id.split, id.shard);
  const std::vector<InstanceOut> inst =
      make_instances(spec, run, id.split, id.first, id.count, progress, [](const InstanceOut&) {});
  const size_t n = inst.size();
  const int dim = inst.empty() ? 0 : inst[0].layout.at("n").get<int>();

  // scenes.json: one JSON array of the shard's scenes, in instance order.
  std::string scenes = "[\n";
  for (size_t k = 0; k < n; ++k) scenes += scene_to_json(inst[k].scene) + (k + 1 < n ? ",\n" : "\n");
  scenes += "]\n";

  // tau.npy: float32 (n, 4, 64, 128).
  std::vector<float> tau(n * Tau::kSize);
  for (size_t k = 0; k < n; ++k) render_tau_into(inst[k].scene, tau.data() + k * Tau::kSize);

  // solutions.npz
  std::vector<double> x, viol;
  std::vector<std::int32_t> instance, mode, seed_mode, attempt, n_sol, attempts, offsets, sizes, n_modes;
  json seeds = json::array();
  for (size_t k = 0; k < n; ++k) {
    const auto& o = inst[k];
    x.insert(x.end(), o.x.begin(), o.x.end());
    viol.insert(viol.end(), o.violation.begin(), o.violation.end());
    for (size_t s = 0; s < o.mode.size(); ++s) instance.push_back(std::int32_t(id.first + (long long)k));
    mode.insert(mode.end(), o.mode.begin(), o.mode.end());
    seed_mode.insert(seed_mode.end(), o.seed_mode.begin(), o.seed_mode.end());
    attempt.insert(attempt.end(), o.attempt.begin(), o.attempt.end());
    n_sol.push_back(std::int32_t(o.mode.size()));
    attempts.push_back(std::int32_t(o.attempts));
    n_modes.push_back(o.n_modes);
    seeds.push_back(o.scene.seed);
  }
  const size_t ns = mode.size();
  json layout = n ? inst[0].layout : json::object();
  for (const auto& v : layout.value("variables", json::array())) {
    offsets.push_back(v.at("offset").get<int>());
    sizes.push_back(v.at("size").get<int>());
  }
  std::vector<std::int32_t> instance_ids(n);
  for (size_t k = 0; k < n; ++k) instance_ids[k] = std::int32_t(id.first + (long long)k);
  const json meta = {{"format", "dgcs-dataset-shard"}, {"version", kFormatVersion}, {"split", id.split},
                     {"shard", id.shard}, {"first_instance", id.first}, {"instances", n},
                     {"scene_seeds", seeds}, {"spec", spec_json(spec)}};
  const std::string layout_s = layout.dump(), meta_s = meta.dump();
  const size_t V = offsets.size();
  std::vector<NpzEntry> e = {{"x", NpyDtype::kFloat64, {ns, size_t(dim)}, x.data()},
                             {"instance", NpyDtype::kInt32, {ns}, instance.data()},
                             {"mode", NpyDtype::kInt32, {ns}, mode.data()},
                             {"seed_mode", NpyDtype::kInt32, {ns}, seed_mode.data()},
                             {"attempt", NpyDtype::kInt32, {ns}, attempt.data()},
                             {"max_violation", NpyDtype::kFloat64, {ns}, viol.data()},
                             {"instance_ids", NpyDtype::kInt32, {n}, instance_ids.data()},
                             {"n_solutions", NpyDtype::kInt32, {n}, n_sol.data()},
                             {"attempts", NpyDtype::kInt32, {n}, attempts.data()},
                             {"n_modes", NpyDtype::kInt32, {n}, n_modes.data()},
                             {"var_offsets", NpyDtype::kInt32, {V}, offsets.data()},
                             {"var_sizes", NpyDtype::kInt32, {V}, sizes.data()}};
  put_u8(e, "layout", layout_s);
  put_u8(e, "meta", meta_s);

  // stats.json: wall-clock times (the only file that differs between runs).
  json per = json::array();
  double proj_ms = 0, seed_ms = 0, inst_ms = 0;
  int crashed = 0, killed = 0;
  for (const auto& o : inst) {
    per.push_back({{"wall_ms", o.wall_ms}, {"seed_ms", o.seed_ms}, {"projection_ms", o.projection_ms},
                   {"solve_ms_sum", o.solve_ms_sum}, {"attempts", o.attempts}, {"projected", o.projected}, {"solutions", o.mode.size()},
                   {"workers_crashed", o.crashed}, {"watchdog_killed", o.watchdog_killed}});
    proj_ms += o.projection_ms;
    seed_ms += o.seed_ms;
    inst_ms += o.wall_ms;
    crashed += o.crashed;
    killed += o.watchdog_killed;
  }
  const auto tw = Clock::now();
  const std::string npy_tau = encode_npy({n, size_t(Tau::kChannels), size_t(Tau::kHeight), size_t(Tau::kWidth)}, tau.data());
  const std::string npz = encode_npz(e);
  const double encode_ms = ms_since(tw);
  json stats = {{"split", id.split}, {"shard", id.shard}, {"instances", per},
                {"wall_ms", ms_since(t0)}, {"projection_ms", proj_ms}, {"seed_ms", seed_ms},
                {"instances_ms", inst_ms}, {"encode_ms", encode_ms}, {"workers", run.workers < 0 ? online_cpus() : run.workers},
                {"workers_crashed", crashed}, {"watchdog_killed", killed}};

  fs::create_directories(fs::path(base).parent_path());
  const std::map<std::string, const std::string*> files = {
      {"scenes.json", &scenes}, {"tau.npy", &npy_tau}, {"solutions.npz", &npz}};
  const std::string stats_s = stats.dump(2) + "\n";
  json rec_files = json::object();
  for (const auto& [name, bytes] : files) {
    write_file_atomic(base + "." + name, *bytes);
    rec_files[name] = {{"bytes", bytes->size()}, {"sha256", sha256_hex(*bytes)}};
  }
  write_file_atomic(base + ".stats.json", stats_s);
  rec_files["stats.json"] = {{"bytes", stats_s.size()}, {"sha256", sha256_hex(stats_s)}};
  json record = {{"split", id.split}, {"shard", id.shard}, {"first_instance", id.first}, {"instances", id.count},
                 {"solutions", ns}, {"attempts", 0}, {"files", rec_files}, {"wall_ms", ms_since(t0)},
                 {"spec_sha256", spec_sha256(spec)}};
  long long att = 0;
  for (auto a : attempts) att += a;
  record["attempts"] = att;
  // The record is the commit point: a shard without a record (or whose files do not match it)
  // is not done.
  write_file_atomic(base + ".record.json", record.dump(2) + "\n");
  return record;
}

std::string spec_sha256(const DatasetSpec& spec) { return sha256_hex(spec_json(spec).dump()); }

json read_record(const std::string& dir, const ShardId& id, const DatasetSpec& spec, std::string* why) {
  const std::string path = shard_base(dir, id.split, id.shard) + ".record.json";
  if (!fs::exists(path)) {
    if (why) *why = "missing";
    return nullptr;
  }
  try {
    json r = json::parse(read_file(path));
    if (r.at("split") != id.split || r.at("shard") != id.shard || r.at("first_instance") != id.first ||
        r.at("instances") != id.count) {
      if (why) *why = path + ": describes another shard";
      return nullptr;
    }
    // a shard made with other arguments (copied in from another part's folder): not this
    // dataset's (records written before the field have none and are taken as they are)
    if (r.contains("spec_sha256") && r.at("spec_sha256") != spec_sha256(spec)) {
      if (why) *why = path + ": made with other arguments (another --seed, --projector, --solutions, ...)";
      return nullptr;
    }
    for (const char* f : kDataFiles) {
      const json& fe = r.at("files").at(f);
      const std::string p = shard_base(dir, id.split, id.shard) + "." + f;
      if (!fs::exists(p)) {
        if (why) *why = p + ": missing";
        return nullptr;
      }
      std::uint64_t size = 0;
      const std::string sha = sha256_file(p, &size);
      if (size != fe.at("bytes").get<std::uint64_t>()) {
        if (why) *why = p + ": " + std::to_string(size) + " bytes, the record says " + std::to_string(fe.at("bytes").get<std::uint64_t>()) + " (truncated or corrupted)";
        return nullptr;
      }
      if (sha != fe.at("sha256").get<std::string>()) {
        if (why) *why = p + ": SHA-256 mismatch (corrupted)";
        return nullptr;
      }
    }
    return r;
  } catch (const json::exception& e) {
    if (why) *why = path + ": unreadable record (" + e.what() + ")";
    return nullptr;
  }
}

// ---------------------------------------------------------------------------------------------
// Progress

Progress::Progress(long long total_instances, long long total_wanted, int mode, bool quiet, std::string prefix,
                   double every_s)
    : total_(total_instances), wanted_(total_wanted), quiet_(quiet), prefix_(std::move(prefix)), every_s_(every_s),
      t0_(Clock::now()) {
  bar_ = mode < 0 ? ::isatty(2) : mode > 0;
}

void Progress::skip(long long instances, long long wanted) {
  total_ -= instances;
  wanted_ -= wanted;
}

void Progress::instance_done(long long solutions, long long attempts, long long projected, long long wanted) {
  ++instances_;
  solutions_ += solutions;
  attempts_ += attempts;
  projections_ += projected;
  shortfall_ += std::max(0ll, wanted - solutions);  // an instance short of its target is done all the same
  if (bar_) tick(0, 0);
}

// "projections P done, ~R to go; solutions S/W; instances I/N; X proj/s; success Y %; ETA h:mm:ss"
std::string Progress::line(long long live_p, long long live_s, bool bar) const {
  const double s = std::chrono::duration<double>(Clock::now() - t0_).count();
  const long long p = projections_ + live_p, sol = solutions_ + live_s;
  const long long left_sol = std::max(0ll, wanted_ - sol - shortfall_);
  // success so far (before any solve: the datasets' first guess, 0.8; at least 2 %)
  const double success = p > 0 ? std::max(0.02, double(sol) / double(p)) : 0.8;
  const long long left_p = instances_ >= total_ ? 0 : (long long)std::ceil(double(left_sol) / success);
  const double rate = s > 0 ? double(p) / s : 0;
  const double eta = rate > 0 ? double(left_p) / rate : 0;
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "projections %lld done, ~%lld to go; solutions %lld/%lld; instances %lld/%lld; %.1f proj/s; success %.1f%%; "
                "ETA %s",
                p, left_p, sol, wanted_, instances_, total_, rate, p ? 100.0 * double(sol) / double(p) : 0.0,
                format_eta(eta).c_str());
  if (!bar) return buf;
  const double frac = (p + left_p) > 0 ? double(p) / double(p + left_p) : 1;
  const int width = 30, filled = std::min(width, int(frac * width));
  return "[" + std::string(size_t(filled), '#') + std::string(size_t(width - filled), '.') + "] " + buf;
}

void Progress::tick(long long live_projections, long long live_solutions) {
  if (quiet_) return;
  const double s = std::chrono::duration<double>(Clock::now() - t0_).count();
  if (s - last_draw_ < (bar_ ? 0.2 : every_s_) && !(bar_ && instances_ >= total_)) return;
  last_draw_ = s;
  if (bar_) {
    std::fprintf(stderr, "\r%s%s   ", prefix_.c_str(), line(live_projections, live_solutions, true).c_str());
    if (instances_ >= total_) std::fprintf(stderr, "\n");
    std::fflush(stderr);
    return;
  }
  log("progress: " + line(live_projections, live_solutions, false));
}

void Progress::log(const std::string& text) {
  if (quiet_) return;
  if (bar_) std::fprintf(stderr, "\r\033[K");
  std::fprintf(stderr, "%s%s\n", prefix_.c_str(), text.c_str());
  std::fflush(stderr);
}

void Progress::shard_done(const ShardId& id) {
  if (quiet_ || bar_) return;
  log("shard " + id.split + "/" + [&] {
    char b[16];
    std::snprintf(b, sizeof b, "%05d", id.shard);
    return std::string(b);
  }() + " done: " + line(0, 0, false));
  last_draw_ = std::chrono::duration<double>(Clock::now() - t0_).count();
}

std::string format_eta(double s) {
  char buf[32];
  const long long t = (long long)std::llround(std::max(0.0, s));
  std::snprintf(buf, sizeof buf, "%lld:%02lld:%02lld", t / 3600, (t / 60) % 60, t % 60);
  return buf;
}

// ---------------------------------------------------------------------------------------------
// Manifest

void check_or_init_manifest(const DatasetSpec& spec, const std::string& dir) {
  const fs::path m = fs::path(dir) / "manifest.json";
  if (fs::exists(m)) {
    json j;
    try {
      j = json::parse(read_file(m.string()));
    } catch (const json::exception& e) {
      throw Error(m.string() + ": unreadable manifest (" + e.what() + "); not a dgcs dataset, or damaged");
    }
    if (j.value("format", "") != "dgcs-dataset")
      throw Error(m.string() + ": not a dgcs dataset manifest");
    if (j.value("version", 0) != kFormatVersion)
      throw Error(m.string() + ": a dataset of format version " + std::to_string(j.value("version", 0)) +
                  "; this program writes version " + std::to_string(kFormatVersion) +
                  " (another seed sequence, scene distribution or problem): it cannot resume it; choose another --out");
    const json want = spec_json(spec), have = j.value("spec", json::object());
    if (want != have) {
      std::string diff;
      for (auto it = want.begin(); it != want.end(); ++it)
        if (!have.contains(it.key()) || have[it.key()] != it.value())
          diff += "\n  " + it.key() + ": " + (have.contains(it.key()) ? have[it.key()].dump() : "(absent)") +
                  " in the dataset, " + it.value().dump() + " now";
      throw Error("'" + dir + "' holds a dataset made with other arguments; run again with the same arguments to "
                  "resume it, or choose another --out:" + diff);
    }
    return;
  }
  if (fs::exists(dir) && !fs::is_directory(dir)) throw Error("--out '" + dir + "' exists and is not a folder");
  if (fs::exists(dir) && !fs::is_empty(dir))
    throw Error("--out '" + dir + "' is not empty and holds no dataset manifest: refusing to write into it");
  fs::create_directories(dir);
  write_manifest(spec, dir, json::array(), false, 1);
}

void write_manifest(const DatasetSpec& spec, const std::string& dir, const json& shards, bool complete, int ranks) {
  long long inst = 0, sol = 0, att = 0;
  for (const auto& r : shards) {
    inst += r.at("instances").get<long long>();
    sol += r.at("solutions").get<long long>();
    att += r.at("attempts").get<long long>();
  }
  json j = {{"format", "dgcs-dataset"}, {"version", kFormatVersion}, {"dgcs_version", DGCS_DATASET_VERSION},
            {"spec", spec_json(spec)}, {"complete", complete}, {"shards_total", all_shards(spec).size()},
            {"instances", inst}, {"solutions", sol}, {"attempts", att}, {"last_run_ranks", ranks},
            {"scene_seeds", {{"train", "seed * 2^32 + i"}, {"test", "seed * 2^32 + 2^31 + i"}}},
            {"attempt_cap", {{"train", dataset_attempt_cap(spec, "train")}, {"test", dataset_attempt_cap(spec, "test")}}},
            {"shards", shards}};
  write_file_atomic((fs::path(dir) / "manifest.json").string(), j.dump(2) + "\n");
}

void remove_temp_files(const std::string& dir) {
  for (const std::string split : {"train", "test"}) {
    const fs::path p = fs::path(dir) / split;
    if (!fs::is_directory(p)) continue;
    for (const auto& e : fs::directory_iterator(p))
      if (e.path().filename().string().find(".tmp.") != std::string::npos) fs::remove(e.path());
  }
}

}  // namespace dataset_detail

std::string verify_shard(const std::string& dir, const std::string& split, int shard) {
  const fs::path m = fs::path(dir) / "manifest.json";
  const DatasetSpec spec = spec_from_json(json::parse(read_file(m.string())).at("spec"));
  for (const auto& id : all_shards(spec))
    if (id.split == split && id.shard == shard) {
      std::string why;
      if (read_record(dir, id, spec, &why).is_null()) return split + "/shard " + std::to_string(shard) + ": " + why;
      return "";
    }
  return split + "/shard " + std::to_string(shard) + ": no such shard";
}

// ---------------------------------------------------------------------------------------------
// Generate (single process; the MPI variant in dataset_mpi.cpp shares the pieces)

GenerateSummary generate_dataset(const DatasetSpec& spec, const DatasetRun& run) {
  task_spec(spec.task);  // throws for an unknown or unimplemented task, naming the known ones
  require_dataset_projector(spec.projector);
  if (spec.problems < 0 || spec.problems >= (1ll << 31) || spec.test_problems < 0 || spec.test_problems >= (1ll << 31))
    throw Error("--problems and --test-problems must be in 0 .. 2^31 - 1");
  if (spec.solutions < 1 || spec.test_solutions < 1) throw Error("--solutions and --test-solutions must be >= 1");
  if (spec.solutions >= (1ll << 30) || spec.test_solutions >= (1ll << 30) || spec.max_attempts >= (1ll << 30))
    throw Error("--solutions, --test-solutions, --max-attempts must be < 2^30");
  if (spec.shard_size < 1) throw Error("--shard-size must be >= 1");
  if (spec.seed >= (1ull << 32)) throw Error("--seed must be < 2^32");
  if (spec.max_iter < 1) throw Error("--max-iter must be >= 1");
  if (spec.max_attempts < 0) throw Error("--max-attempts must be >= 0 (0: automatic)");
  if (spec.projector == "gpu" && !run.gpu_projector)
    throw Error("--projector gpu: no GPU projector here (dgcs built without CUDA, or no CUDA device present)");
  if (run.shard_rounds && spec.projector != "batched" && spec.projector != "gpu")
    throw Error("--rounds goes with --projector batched or gpu (the Ipopt pool projects instance by instance), not " +
                spec.projector);
  return generate_dataset_ranks(spec, run);
}

}  // namespace dgcs
