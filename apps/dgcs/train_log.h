// The training log of `dgcs train` (both models): CSV rows, their picture, output path checks.
#pragma once

#include <string>

#include "dgcs/nn/gan_trainer.h"

namespace dgcs::cli {

// One CSV row: the step's losses (nan on row 0, before training) and the held-out metric (nan
// on the steps without an evaluation). The factored model writes the sums over its factors.
std::string csv_row(long long step, const dgcs::nn::GanStepLog* l, const dgcs::nn::HeldOutMetric* h);
extern const char* const kCsvHeader;

// The loss log as a picture (five panels: critic loss, generator adversarial term, the batches'
// analytic term, held-out mean ||phi||^2 and median max violation).
void plot_losses(const std::string& path, const std::string& csv);

// A path we are about to write: its folder must exist and be writable, and it must not be a folder.
void check_writable(const std::string& option, const std::string& p);

}  // namespace dgcs::cli
