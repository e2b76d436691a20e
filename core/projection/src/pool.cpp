// The worker-process pool of projections (pool.h).
#include "dgcs/projection/pool.h"

#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "dgcs/error.h"

namespace dgcs {

namespace {

using Clock = std::chrono::steady_clock;

double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

// --- blocking full reads / writes on a socket (no SIGPIPE)
bool write_all(int fd, const void* data, size_t n) {
  const char* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t w = ::send(fd, p, n, MSG_NOSIGNAL);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    p += w;
    n -= size_t(w);
  }
  return true;
}
bool read_all(int fd, void* data, size_t n) {
  char* p = static_cast<char*>(data);
  while (n > 0) {
    const ssize_t r = ::read(fd, p, n);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) return false;  // EOF: the peer is gone
    p += r;
    n -= size_t(r);
  }
  return true;
}

// --- the result message: [u32 payload bytes][payload]
template <class T>
void put(std::string& s, const T& v) { s.append(reinterpret_cast<const char*>(&v), sizeof(T)); }
template <class T>
bool get(const std::string& s, size_t& pos, T& v) {
  if (pos + sizeof(T) > s.size()) return false;
  std::memcpy(&v, s.data() + pos, sizeof(T));
  pos += sizeof(T);
  return true;
}

std::string encode(std::int64_t index, const ProjectionResult& r) {
  std::string p;
  put(p, index);
  put(p, std::int32_t(r.status));
  put(p, std::int32_t(r.iterations));
  put(p, std::uint8_t(r.feasible));
  put(p, r.wall_ms);
  put(p, r.max_violation);
  put(p, r.objective);
  put(p, std::uint32_t(r.x.size()));
  p.append(reinterpret_cast<const char*>(r.x.data()), sizeof(double) * r.x.size());
  put(p, std::uint8_t(r.stopped_early));
  put(p, std::uint32_t(r.infeasibility.size()));
  p.append(reinterpret_cast<const char*>(r.infeasibility.data()), sizeof(double) * r.infeasibility.size());
  put(p, std::uint32_t(r.error.size()));
  p += r.error;
  std::string msg;
  put(msg, std::uint32_t(p.size()));
  return msg + p;
}

bool decode(const std::string& p, std::int64_t& index, ProjectionResult& r) {
  size_t pos = 0;
  std::int32_t st, it;
  std::uint8_t fe;
  std::uint32_t nx, ne;
  if (!get(p, pos, index) || !get(p, pos, st) || !get(p, pos, it) || !get(p, pos, fe) || !get(p, pos, r.wall_ms) ||
      !get(p, pos, r.max_violation) || !get(p, pos, r.objective) || !get(p, pos, nx))
    return false;
  if (pos + sizeof(double) * size_t(nx) > p.size()) return false;
  r.x.resize(nx);
  std::memcpy(r.x.data(), p.data() + pos, sizeof(double) * nx);
  pos += sizeof(double) * nx;
  std::uint8_t se;
  std::uint32_t nt;
  if (!get(p, pos, se) || !get(p, pos, nt) || pos + sizeof(double) * size_t(nt) > p.size()) return false;
  r.stopped_early = se != 0;
  r.infeasibility.resize(nt);
  std::memcpy(r.infeasibility.data(), p.data() + pos, sizeof(double) * nt);
  pos += sizeof(double) * nt;
  if (!get(p, pos, ne) || pos + ne != p.size()) return false;
  r.error.assign(p.data() + pos, ne);
  r.status = st;
  r.iterations = it;
  r.feasible = fe != 0;
  return true;
}

// The child: solve the indices the parent sends until it closes the socket.
// Seed i belongs to problems[problem_of[i]].
[[noreturn]] void worker_main(int fd, const std::vector<const Problem*>& problems, const std::vector<int>& problem_of,
                              const std::vector<std::vector<double>>& seeds, const ProjectionOptions& options) {
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // die with the parent
  int code = 0;
  try {
    Projector projector(options);
    for (;;) {
      std::int64_t index;
      if (!read_all(fd, &index, sizeof index) || index < 0) break;
      ProjectionResult r;
      if (index >= std::int64_t(seeds.size())) {
        r.error = "bad seed index";
      } else {
        r = projector.project(*problems[size_t(problem_of[size_t(index)])], seeds[size_t(index)]);
      }
      const std::string msg = encode(index, r);
      if (!write_all(fd, msg.data(), msg.size())) break;
    }
  } catch (...) {
    code = 3;
  }
  ::close(fd);
  ::_exit(code);  // no atexit handlers, no flushing of the parent's stdio buffers
}

struct Worker {
  pid_t pid = -1;
  int fd = -1;
  std::int64_t task = -1;  // the seed it is on, -1 idle
  Clock::time_point started;
};

std::string describe_exit(int wstatus) {
  if (WIFSIGNALED(wstatus)) {
    const int s = WTERMSIG(wstatus);
    const char* name = ::strsignal(s);
    return "worker crashed (signal " + std::to_string(s) + (name ? std::string(", ") + name : "") + ")";
  }
  if (WIFEXITED(wstatus)) return "worker exited (code " + std::to_string(WEXITSTATUS(wstatus)) + ")";
  return "worker ended";
}

// The result of a seed the pool could not (or did not) finish: x = the seed, not feasible.
ProjectionResult unfinished(const std::vector<double>& seed, int status, std::string error, double wall_ms = 0) {
  ProjectionResult r;
  r.x = seed;
  r.status = status;
  r.wall_ms = wall_ms;
  r.max_violation = std::numeric_limits<double>::infinity();
  r.error = std::move(error);
  return r;
}

std::string cancelled_error(int stop_after) {
  return "cancelled: " + std::to_string(stop_after) + " feasible result(s) were in";
}

}  // namespace

ProjectionResult cancelled_result(const std::vector<double>& seed, int stop_after_feasible, double wall_ms) {
  return unfinished(seed, kStatusCancelled, cancelled_error(stop_after_feasible), wall_ms);
}

namespace {

class Pool {
 public:
  Pool(const std::vector<const Problem*>& problems, const std::vector<int>& problem_of,
       const std::vector<std::vector<double>>& seeds, const ProjectionOptions& options, int n_workers,
       double watchdog_ms, int stop_after_feasible, Clock::time_point t0)
      : problems_(problems), problem_of_(problem_of), seeds_(seeds), options_(options), watchdog_ms_(watchdog_ms),
        stop_after_(stop_after_feasible), t0_(t0), workers_(size_t(n_workers)) {}

  ~Pool() {  // whatever happened: no child outlives the call
    for (auto& w : workers_) stop(w, true);
  }

  std::vector<ProjectionResult> run(PoolStats& stats) {
    const size_t n = seeds_.size();
    std::vector<ProjectionResult> results(n);
    std::vector<bool> done(n, false);
    size_t next = 0, n_done = 0;
    int idle_deaths = 0, n_feasible = 0;
    for (auto& w : workers_) start(w);
    stats.workers = int(workers_.size());
    while (n_done < n) {
      // hand out work
      for (auto& w : workers_) {
        if (w.pid < 0 && next < n) start(w);
        if (w.pid >= 0 && w.task < 0 && next < n) {
          const std::int64_t idx = std::int64_t(next);
          if (write_all(w.fd, &idx, sizeof idx)) {
            w.task = idx;
            w.started = Clock::now();
            ++next;
          } else {
            reap(w, results, done, n_done, stats, idle_deaths);
          }
        }
      }
      if (n_done >= n) break;
      // wait for results (or the watchdog's next deadline)
      std::vector<pollfd> pfds;
      std::vector<Worker*> owners;
      int timeout = 200;
      const auto now = Clock::now();
      for (auto& w : workers_) {
        if (w.pid < 0) continue;
        pfds.push_back({w.fd, POLLIN, 0});
        owners.push_back(&w);
        if (w.task >= 0 && watchdog_ms_ > 0) {
          const double left = watchdog_ms_ - ms_between(w.started, now);
          timeout = std::min(timeout, std::max(0, int(left) + 1));
        }
      }
      if (pfds.empty()) {
        if (idle_deaths > 3 * int(workers_.size()) + 3)
          fail_remaining(results, done, n_done, next, "no worker process could be kept running");
        continue;
      }
      const int pr = ::poll(pfds.data(), pfds.size(), timeout);
      if (pr < 0 && errno != EINTR) throw Error(std::string("poll failed: ") + std::strerror(errno));
      for (size_t k = 0; pr > 0 && k < pfds.size(); ++k) {
        if (!(pfds[k].revents & (POLLIN | POLLHUP | POLLERR))) continue;
        Worker& w = *owners[k];
        std::uint32_t len = 0;
        std::string payload;
        std::int64_t idx = -1;
        ProjectionResult r;
        bool ok = read_all(w.fd, &len, sizeof len) && len < (1u << 30);
        if (ok) {
          payload.resize(len);
          ok = read_all(w.fd, &payload[0], len) && decode(payload, idx, r) && idx == w.task;
        }
        if (!ok) {
          reap(w, results, done, n_done, stats, idle_deaths);
          continue;
        }
        if (r.feasible && n_feasible++ == 0) stats.first_feasible_ms = ms_between(t0_, Clock::now());
        results[size_t(idx)] = std::move(r);
        done[size_t(idx)] = true;
        ++n_done;
        w.task = -1;
      }
      if (stop_after_ > 0 && n_feasible >= stop_after_) {
        cancel_remaining(results, done, n_done, next, stats);
        break;
      }
      // watchdog
      if (watchdog_ms_ > 0) {
        const auto t = Clock::now();
        for (auto& w : workers_) {
          if (w.pid < 0 || w.task < 0 || ms_between(w.started, t) <= watchdog_ms_) continue;
          const std::int64_t idx = w.task;
          const double ran = ms_between(w.started, t);
          stop(w, true);
          results[size_t(idx)] = unfinished(seeds_[size_t(idx)], kStatusWatchdogKilled,
                                            "killed by the watchdog after " + std::to_string(int(ran)) + " ms (limit " +
                                                std::to_string(int(watchdog_ms_)) + " ms)",
                                            ran);
          done[size_t(idx)] = true;
          ++n_done;
          ++stats.watchdog_killed;
        }
      }
    }
    for (auto& w : workers_) stop(w, false);
    stats.workers_started = started_;
    return results;
  }

 private:
  void start(Worker& w) {
    int sv[2];
    if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0)
      throw Error(std::string("socketpair failed: ") + std::strerror(errno));
    const pid_t pid = ::fork();
    if (pid < 0) {
      ::close(sv[0]);
      ::close(sv[1]);
      throw Error(std::string("fork failed: ") + std::strerror(errno));
    }
    if (pid == 0) {
      ::close(sv[0]);
      for (auto& o : workers_)
        if (o.fd >= 0) ::close(o.fd);
      worker_main(sv[1], problems_, problem_of_, seeds_, options_);
    }
    ::close(sv[1]);
    w.pid = pid;
    w.fd = sv[0];
    w.task = -1;
    ++started_;
  }

  // Closes the socket and waits for the child; kill first when `kill` is set.
  void stop(Worker& w, bool kill) {
    if (w.pid < 0) return;
    if (kill) ::kill(w.pid, SIGKILL);
    ::close(w.fd);  // an idle child reads EOF and exits
    int st = 0;
    while (::waitpid(w.pid, &st, 0) < 0 && errno == EINTR) {
    }
    w.pid = -1;
    w.fd = -1;
    w.task = -1;
  }

  // The child is gone (EOF or a broken message): wait for it, report its seed.
  void reap(Worker& w, std::vector<ProjectionResult>& results, std::vector<bool>& done, size_t& n_done,
            PoolStats& stats, int& idle_deaths) {
    ::close(w.fd);
    int st = 0;
    pid_t got;
    while ((got = ::waitpid(w.pid, &st, 0)) < 0 && errno == EINTR) {
    }
    const std::string why = got == w.pid ? describe_exit(st) : "worker lost";
    if (w.task >= 0) {
      const size_t idx = size_t(w.task);
      results[idx] = unfinished(seeds_[idx], kStatusWorkerCrashed, why, ms_between(w.started, Clock::now()));
      done[idx] = true;
      ++n_done;
      ++stats.crashed;
    } else {
      ++idle_deaths;
    }
    w.pid = -1;
    w.fd = -1;
    w.task = -1;
  }

  // stop_after_feasible is met: the busy workers are killed, every unfinished seed is cancelled.
  void cancel_remaining(std::vector<ProjectionResult>& results, std::vector<bool>& done, size_t& n_done, size_t& next,
                        PoolStats& stats) {
    for (auto& w : workers_)
      if (w.task >= 0) stop(w, true);
    stats.cancelled += finish_remaining(results, done, n_done, next, kStatusCancelled, cancelled_error(stop_after_));
  }

  void fail_remaining(std::vector<ProjectionResult>& results, std::vector<bool>& done, size_t& n_done, size_t& next,
                      const std::string& why) {
    finish_remaining(results, done, n_done, next, kStatusWorkerCrashed, why);
  }

  // Every seed not done gets `status` and `error`; nothing is handed out after. Returns how many.
  int finish_remaining(std::vector<ProjectionResult>& results, std::vector<bool>& done, size_t& n_done, size_t& next,
                       int status, const std::string& error) {
    int count = 0;
    for (size_t i = 0; i < results.size(); ++i) {
      if (done[i]) continue;
      results[i] = unfinished(seeds_[i], status, error);
      done[i] = true;
      ++n_done;
      ++count;
    }
    next = results.size();
    return count;
  }

  const std::vector<const Problem*>& problems_;
  const std::vector<int>& problem_of_;
  const std::vector<std::vector<double>>& seeds_;
  const ProjectionOptions& options_;
  double watchdog_ms_;
  int stop_after_;
  Clock::time_point t0_;
  std::vector<Worker> workers_;
  int started_ = 0;
};

}  // namespace

int online_cpus() {
  const long n = ::sysconf(_SC_NPROCESSORS_ONLN);
  return n > 0 ? int(n) : 1;
}

std::vector<ProjectionResult> project_all(const std::vector<const Problem*>& problems, const std::vector<int>& problem_of,
                                          const std::vector<std::vector<double>>& seeds,
                                          const ProjectionOptions& options, const PoolOptions& pool,
                                          PoolStats* stats_out) {
  validate(options);
  if (pool.stop_after_feasible < 0)
    throw Error("project_all: stop_after_feasible must be >= 0, got " + std::to_string(pool.stop_after_feasible));
  if (problem_of.size() != seeds.size())
    throw Error("project_all: " + std::to_string(problem_of.size()) + " problem indices for " +
                std::to_string(seeds.size()) + " seeds");
  for (size_t i = 0; i < problem_of.size(); ++i)
    if (problem_of[i] < 0 || size_t(problem_of[i]) >= problems.size() || !problems[size_t(problem_of[i])])
      throw Error("project_all: seed " + std::to_string(i) + " names problem " + std::to_string(problem_of[i]) +
                  " of " + std::to_string(problems.size()));
  const auto t0 = Clock::now();
  PoolStats stats;
  std::vector<ProjectionResult> results;
  int workers = pool.workers < 0 ? online_cpus() : pool.workers;
  if (seeds.empty()) workers = 0;
  workers = std::min<long long>(workers, (long long)seeds.size());
  if (workers == 0) {
    Projector projector(options);
    results.reserve(seeds.size());
    int n_feasible = 0;
    for (size_t i = 0; i < seeds.size(); ++i) {
      if (pool.stop_after_feasible > 0 && n_feasible >= pool.stop_after_feasible) {
        results.push_back(cancelled_result(seeds[i], pool.stop_after_feasible));
        ++stats.cancelled;
        continue;
      }
      results.push_back(projector.project(*problems[size_t(problem_of[i])], seeds[i]));
      if (results.back().feasible && n_feasible++ == 0) stats.first_feasible_ms = ms_between(t0, Clock::now());
    }
  } else {
    { Projector check(options); }  // invalid Ipopt options fail here, in the caller's process
    double watchdog = pool.watchdog_ms;
    if (watchdog == 0) watchdog = options.time_budget_ms > 0 ? 4 * options.time_budget_ms + 2000 : -1;
    Pool p(problems, problem_of, seeds, options, workers, watchdog, pool.stop_after_feasible, t0);
    results = p.run(stats);
  }
  stats.wall_ms = ms_between(t0, Clock::now());
  if (stats_out) *stats_out = stats;
  return results;
}

std::vector<ProjectionResult> project_all(const Problem& problem, const std::vector<std::vector<double>>& seeds,
                                          const ProjectionOptions& options, const PoolOptions& pool,
                                          PoolStats* stats_out) {
  return project_all(std::vector<const Problem*>{&problem}, std::vector<int>(seeds.size(), 0), seeds, options, pool,
                     stats_out);
}

}  // namespace dgcs
