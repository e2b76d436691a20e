// The generation loop over shards; with MPI (DGCS_WITH_MPI, run under mpirun) rank r of K takes
// shards r, r + K, ... (of the list train shards then test shards) and rank 0 writes the manifest
// after a barrier. Without MPI, or outside mpirun, one process takes every shard, or with
// DatasetRun::part/parts (`--part R/K`) the shards of part R alone.
#include <chrono>
#include <cstdlib>
#include <cstdio>
#include <string>
#include <thread>

#include "dataset_internal.h"
#include "dgcs/error.h"

#ifdef DGCS_WITH_MPI
#include <mpi.h>
#endif

namespace dgcs {

bool dataset_mpi_built() {
#ifdef DGCS_WITH_MPI
  return true;
#else
  return false;
#endif
}

std::string dataset_mpiexec() {
#ifdef DGCS_MPIEXEC
  return DGCS_MPIEXEC;
#else
  return "";
#endif
}

namespace dataset_detail {

namespace {

// Under a launcher? (OpenMPI, MPICH/Hydra, PMIx set these.)
bool launched_by_mpirun() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"})
    if (std::getenv(v)) return true;
  return false;
}

struct Ranks {
  int rank = 0, size = 1;
  bool mpi = false;
  Ranks() {
#ifdef DGCS_WITH_MPI
    if (launched_by_mpirun()) {
      int inited = 0;
      MPI_Initialized(&inited);
      if (!inited) MPI_Init(nullptr, nullptr);
      MPI_Comm_rank(MPI_COMM_WORLD, &rank);
      MPI_Comm_size(MPI_COMM_WORLD, &size);
      mpi = true;
    }
#endif
  }
  ~Ranks() {
#ifdef DGCS_WITH_MPI
    if (mpi) {
      int fin = 0;
      MPI_Finalized(&fin);
      if (!fin) MPI_Finalize();
    }
#endif
  }
  void barrier() {
#ifdef DGCS_WITH_MPI
    if (mpi) MPI_Barrier(MPI_COMM_WORLD);
#endif
  }
  // Rank 0's status (0 ok, 1 failed) and message to every rank.
  void broadcast(int* ok, std::string* msg) {
#ifdef DGCS_WITH_MPI
    if (!mpi) return;
    MPI_Bcast(ok, 1, MPI_INT, 0, MPI_COMM_WORLD);
    int n = int(msg->size());
    MPI_Bcast(&n, 1, MPI_INT, 0, MPI_COMM_WORLD);
    msg->resize(size_t(n));
    if (n) MPI_Bcast(msg->data(), n, MPI_CHAR, 0, MPI_COMM_WORLD);
#else
    (void)ok;
    (void)msg;
#endif
  }
  // Any rank failed? (logical or of `failed` over the ranks)
  int any(int failed) {
#ifdef DGCS_WITH_MPI
    if (!mpi) return failed;
    int out = 0;
    MPI_Allreduce(&failed, &out, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
    return out;
#else
    return failed;
#endif
  }
  void sum(long long* v) {
#ifdef DGCS_WITH_MPI
    if (mpi) MPI_Allreduce(MPI_IN_PLACE, v, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
#else
    (void)v;
#endif
  }
};

}  // namespace

GenerateSummary generate_dataset_ranks(const DatasetSpec& spec, const DatasetRun& run) {
  const auto t0 = std::chrono::steady_clock::now();
  Ranks ranks;
  GenerateSummary sum;
  const bool split_by_part = run.parts > 1;
  if (run.parts < 1 || run.part < 0 || run.part >= run.parts)
    throw Error("--part " + std::to_string(run.part) + "/" + std::to_string(run.parts) + ": R must be in 0 .. K - 1 and K >= 1");
  if (split_by_part) {
    if (ranks.mpi) throw Error("--part splits the shards without MPI: under mpirun the ranks split them already (drop --part)");
    ranks.rank = run.part;
    ranks.size = run.parts;
  }
  sum.ranks = ranks.size;

  // 1. Rank 0 checks (or creates) the manifest; every rank learns the outcome.
  int ok = 1;
  std::string msg;
  if (ranks.rank == 0 || split_by_part) {  // a part may run alone, in a folder of its own
    try {
      // parts started at once in one folder: another may be between making the folder and
      // renaming its manifest into place; give it a few seconds before calling the folder foreign
      for (int tries = 0;; ++tries) {
        try {
          check_or_init_manifest(spec, run.out);
          break;
        } catch (const Error& e) {
          if (!split_by_part || tries >= 20 || std::string(e.what()).find("holds no dataset manifest") == std::string::npos) throw;
          std::this_thread::sleep_for(std::chrono::milliseconds(250));
        }
      }
      // another part may be writing into this folder now: its temp files are not stale
      if (!split_by_part) remove_temp_files(run.out);
    } catch (const std::exception& e) {
      ok = 0;
      msg = e.what();
    }
  }
  ranks.broadcast(&ok, &msg);
  if (!ok) throw Error(msg);

  // 2. This rank's shards: skip intact ones, (re)make the others.
  const auto shards = all_shards(spec);
  sum.shards_total = int(shards.size());
  long long mine_instances = 0, mine_wanted = 0;
  auto wanted = [&](const ShardId& id) { return id.count * (id.split == "test" ? spec.test_solutions : spec.solutions); };
  for (size_t s = size_t(ranks.rank); s < shards.size(); s += size_t(ranks.size)) {
    mine_instances += shards[s].count;
    mine_wanted += wanted(shards[s]);
  }
  std::string prefix = ranks.size > 1 ? "[rank " + std::to_string(ranks.rank) + "/" + std::to_string(ranks.size) + "] " : "";
  Progress progress(mine_instances, mine_wanted, ranks.size > 1 ? 0 : run.progress, run.quiet, prefix, run.progress_every_s);
  int failed = 0;
  std::string error;
  long long done_before = 0, made = 0, regenerated = 0;
  try {
    for (size_t s = size_t(ranks.rank); s < shards.size(); s += size_t(ranks.size)) {
      const ShardId& id = shards[s];
      std::string why;
      if (!read_record(run.out, id, spec, &why).is_null()) {
        ++done_before;
        progress.skip(id.count, wanted(id));
        continue;
      }
      if (why != "missing") {
        progress.log("shard " + id.split + "/" + std::to_string(id.shard) + " is damaged, regenerating it: " + why);
        ++regenerated;
      }
      make_shard(spec, run, id, &progress);
      ++made;
      progress.shard_done(id);
      if (run.on_shard) run.on_shard(id.split, id.shard);
    }
  } catch (const std::exception& e) {
    failed = 1;
    error = e.what();
  }
  if (ranks.any(failed)) {
    if (failed) throw Error(error);
    throw Error("another MPI rank failed (see its message)");
  }
  ranks.sum(&done_before);
  ranks.sum(&made);
  ranks.sum(&regenerated);
  sum.shards_done_before = int(done_before);
  sum.shards_made = int(made);
  sum.shards_regenerated = int(regenerated);

  // 3. After every rank is done, rank 0 checks every shard and writes the manifest.
  ranks.barrier();
  ok = 1;
  msg.clear();
  if (ranks.rank == 0 || split_by_part) {
    try {
      nlohmann::json recs = nlohmann::json::array();
      for (const auto& id : shards) {
        std::string why;
        nlohmann::json r = read_record(run.out, id, spec, &why);
        if (r.is_null() && split_by_part) {
          ++sum.shards_missing;  // another part's, not here yet
          continue;
        }
        if (r.is_null()) throw Error("shard " + id.split + "/" + std::to_string(id.shard) + " is not intact after generation: " + why);
        sum.instances += r.at("instances").get<long long>();
        sum.solutions += r.at("solutions").get<long long>();
        sum.attempts += r.at("attempts").get<long long>();
        recs.push_back(r);
      }
      if (sum.shards_missing == 0) write_manifest(spec, run.out, recs, true, ranks.size);
    } catch (const std::exception& e) {
      ok = 0;
      msg = e.what();
    }
  }
  ranks.broadcast(&ok, &msg);
  if (!ok) throw Error(msg);
  ranks.sum(&sum.instances);
  ranks.sum(&sum.solutions);
  ranks.sum(&sum.attempts);
  sum.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return sum;
}

}  // namespace dataset_detail
}  // namespace dgcs
