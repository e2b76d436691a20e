// `dgcs train --model factored`: the factored model's training loop (docs/factored.md), after
// cmd_train.cpp has read and checked the options and the data.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "device_option.h"
#include "dgcs/backend.h"
#include "dgcs/nn/gan_trainer.h"
#include "dgcs/nn/model.h"
#include "dgcs/problem/problem.h"

namespace dgcs::cli {

struct FactoredTrainInputs {
  std::string task;                            // the dataset's task
  std::vector<const Problem*> problems;        // the train instances' problems (problems[0] gives the layout and graph)
  const nn::GanDataset* data = nullptr;        // the train rows (raw x) and tau
  const nn::HeldOutSet* held = nullptr;        // the held-out scenes (may be empty)
  std::string held_from, data_dir;
  nn::GanTrainConfig config;                   // config.beta: every factor's beta unless `betas` names it
  std::map<std::string, double> betas;         // --betas v=b,...
  std::vector<Factor> order;                   // the sampling order (--order; default the task's), checked
  nn::GanModelConfig sizes;                    // z_dim, encoder, feature_dim, hidden widths, slope
  int threads = 1;
  Device device = Device::cpu;                 // the backends (device_option.h)
  int world = 1;                               // data-parallel replicas (--gpus / --replicas; train_replicas.h)
  long long steps = 0, save_every = 0, print_every = 0, eval_every = 0, eval_seeds = 0;
  std::string out;
  std::optional<std::string> log, plot;
};

// "v=b,w=c" -> {v: b, w: c}; throws UsageError on a malformed entry or a negative beta.
std::map<std::string, double> parse_betas(const std::string& text);

int run_train_factored(const FactoredTrainInputs& in);

}  // namespace dgcs::cli
