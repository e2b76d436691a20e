// Pieces shared by dataset.cpp, dataset_ranks.cpp and dataset_inspect.cpp (not installed).
#pragma once

#include <chrono>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dgcs/dataset/dataset.h"
#include "dgcs/projection/projector.h"

namespace dgcs::dataset_detail {

struct ShardId {
  std::string split;  // "train" or "test"
  int shard = 0;      // index within the split
  long long first = 0, count = 0;  // instances [first, first + count) of the split
};

std::string shard_base(const std::string& dir, const std::string& split, int shard);  // DIR/split/shard-00003
nlohmann::json spec_json(const DatasetSpec& s);
DatasetSpec spec_from_json(const nlohmann::json& j);
std::vector<ShardId> all_shards(const DatasetSpec& spec);  // train shards, then test shards
ProjectionOptions projection_options(const DatasetSpec& spec);

std::string format_eta(double seconds);

// Progress of a generate run, counted in projections (docs/dataset-format.md, "Progress"): the
// solutions still wanted over the success rate seen so far are the projections still to do; the
// ETA divides them by the projection rate. Instances still running count through the live
// counters (LiveSlot, shared with the processes that run them), so a long shard reports from
// inside: tick() prints at most every `every_s` seconds (a bar: 0.2 s).
struct LiveSlot {  // in shared memory: one per running instance process (or the serial run)
  long long projections, solutions;
};

class Progress {
 public:
  Progress(long long total_instances, long long total_wanted, int mode, bool quiet, std::string prefix,
           double every_s = 5);
  void skip(long long instances, long long wanted);
  // An instance finished: its solutions (of `wanted`), attempts used, projections made.
  void instance_done(long long solutions, long long attempts, long long projected, long long wanted);
  // The counts of the instances still running (summed over their live slots).
  void tick(long long live_projections, long long live_solutions);
  void shard_done(const ShardId& id);
  void log(const std::string& line);
  long long instances() const { return instances_; }
  long long solutions() const { return solutions_; }
  long long attempts() const { return attempts_; }
  long long projections() const { return projections_; }

 private:
  std::string line(long long live_projections, long long live_solutions, bool bar) const;
  long long total_ = 0, wanted_ = 0, instances_ = 0, solutions_ = 0, attempts_ = 0, projections_ = 0, shortfall_ = 0;
  bool bar_ = false, quiet_ = false;
  std::string prefix_;
  double every_s_ = 5;
  std::chrono::steady_clock::time_point t0_;
  double last_draw_ = -1;
};

// Makes the shard's files, then commits it with its record (DIR/split/shard-N.record.json).
nlohmann::json make_shard(const DatasetSpec& spec, const DatasetRun& run, const ShardId& id, Progress* progress);
// The shard's record if every file matches it (size and SHA-256); null otherwise, *why says why.
// The shard's record when the shard is intact and was made with `spec`, else null and *why.
nlohmann::json read_record(const std::string& dir, const ShardId& id, const DatasetSpec& spec, std::string* why);
std::string spec_sha256(const DatasetSpec& spec);  // the arguments' identity, in each record

void check_or_init_manifest(const DatasetSpec& spec, const std::string& dir);
void write_manifest(const DatasetSpec& spec, const std::string& dir, const nlohmann::json& shards, bool complete, int ranks);
void remove_temp_files(const std::string& dir);

GenerateSummary generate_dataset_ranks(const DatasetSpec& spec, const DatasetRun& run);

}  // namespace dgcs::dataset_detail
