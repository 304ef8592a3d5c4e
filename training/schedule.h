// Learning-rate schedules of the authors' trainers (torch-free).
//
// OneCycleLR is torch.optim.lr_scheduler.OneCycleLR (PyTorch 1.13) with anneal_strategy='linear',
// three_phase=False, cycle_momentum=False, as both train_mvs.py and train_stereo.py build it:
//   initial_lr = max_lr / div_factor, min_lr = initial_lr / final_div_factor,
//   phase 1 ends at e1 = pct_start * total_steps - 1 (lr initial -> max),
//   phase 2 ends at e2 = total_steps - 1           (lr max -> min),
//   lr(n) = linear interpolation inside the phase holding n (n = the scheduler's step count).
// ../shared/docs/igev_reference.md section 9: train_stereo.py steps it once per iteration with
// total_steps = num_steps + 100; train_mvs.py builds total_steps = len(loader) * epochs + 100 but steps
// it once per EPOCH, so its LR stays near initial_lr (8e-6) for the whole run (a bug, kept selectable).
#pragma once

#include <cstdint>
#include <string>

namespace igev::training {

enum class LrScheduleMode {
  kPerStep,   // the one-cycle schedule advanced every optimiser step (train_stereo.py; the paper)
  kPerEpoch,  // advanced once per epoch (train_mvs.py's code as released)
  kConstant,  // max_lr throughout
};

// "step" | "epoch" | "constant"; throws igev::Error for anything else.
LrScheduleMode ParseLrScheduleMode(const std::string& name);
std::string LrScheduleModeName(LrScheduleMode mode);

struct OneCycleOptions {
  double max_lr = 2e-4;            // train_*.py --lr 0.0002
  int64_t total_steps = 100;       // the scheduler's total_steps (num_steps + 100 in the authors' code)
  double pct_start = 0.01;         // train_*.py: pct_start=0.01
  double div_factor = 25;          // PyTorch default
  double final_div_factor = 1e4;   // PyTorch default

  void Check() const;
};

class OneCycleLR {
 public:
  explicit OneCycleLR(const OneCycleOptions& options);
  // The learning rate after `count` scheduler steps (count = 0 right after construction). PyTorch
  // raises past total_steps; here counts beyond total_steps - 1 keep the final value.
  double LearningRate(int64_t count) const;
  const OneCycleOptions& options() const { return options_; }

 private:
  OneCycleOptions options_;
};

// The learning rate of optimiser step `step` (0-based) for a mode: per step -> schedule(step),
// per epoch -> schedule(step / steps_per_epoch), constant -> max_lr.
double ScheduledLearningRate(const OneCycleLR& schedule, LrScheduleMode mode, int64_t step, int64_t steps_per_epoch);

}  // namespace igev::training
