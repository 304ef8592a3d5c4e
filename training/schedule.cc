#include "training/schedule.h"

#include <algorithm>

#include "io/base/check.h"

namespace igev::training {

LrScheduleMode ParseLrScheduleMode(const std::string& name) {
  if (name == "step") return LrScheduleMode::kPerStep;
  if (name == "epoch") return LrScheduleMode::kPerEpoch;
  if (name == "constant") return LrScheduleMode::kConstant;
  THROW_CHECK(false) << "unknown LR schedule '" << name << "' (step | epoch | constant)";
  return LrScheduleMode::kPerStep;
}

std::string LrScheduleModeName(LrScheduleMode mode) {
  switch (mode) {
    case LrScheduleMode::kPerStep: return "step";
    case LrScheduleMode::kPerEpoch: return "epoch";
    case LrScheduleMode::kConstant: return "constant";
  }
  return "?";
}

void OneCycleOptions::Check() const {
  THROW_CHECK_GT(max_lr, 0.0) << "OneCycleOptions.max_lr";
  THROW_CHECK_GE(total_steps, 2) << "OneCycleOptions.total_steps";
  THROW_CHECK(pct_start > 0 && pct_start < 1) << "OneCycleOptions.pct_start must be in (0, 1), got " << pct_start;
  THROW_CHECK_GT(div_factor, 0.0) << "OneCycleOptions.div_factor";
  THROW_CHECK_GT(final_div_factor, 0.0) << "OneCycleOptions.final_div_factor";
}

OneCycleLR::OneCycleLR(const OneCycleOptions& options) : options_(options) { options_.Check(); }

double OneCycleLR::LearningRate(int64_t count) const {
  const double initial = options_.max_lr / options_.div_factor;
  const double min_lr = initial / options_.final_div_factor;
  const double end1 = options_.pct_start * static_cast<double>(options_.total_steps) - 1.0;
  const double end2 = static_cast<double>(options_.total_steps) - 1.0;
  const double n = static_cast<double>(std::min<int64_t>(std::max<int64_t>(count, 0), options_.total_steps - 1));
  // PyTorch: the first phase whose end_step >= n, else the last; pct = (n - start) / (end - start).
  if (n <= end1) {
    // end1 <= 0 would divide by zero in PyTorch (NaN); only reachable for tiny total_steps.
    const double pct = end1 > 0 ? n / end1 : 1.0;
    return (options_.max_lr - initial) * pct + initial;
  }
  const double pct = (n - end1) / (end2 - end1);
  return (min_lr - options_.max_lr) * pct + options_.max_lr;
}

double ScheduledLearningRate(const OneCycleLR& schedule, LrScheduleMode mode, int64_t step, int64_t steps_per_epoch) {
  switch (mode) {
    case LrScheduleMode::kPerStep: return schedule.LearningRate(step);
    case LrScheduleMode::kPerEpoch: return schedule.LearningRate(step / std::max<int64_t>(steps_per_epoch, 1));
    case LrScheduleMode::kConstant: return schedule.options().max_lr;
  }
  return schedule.options().max_lr;
}

}  // namespace igev::training
