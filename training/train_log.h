// The trainer's logs (torch-free): log.csv (one row per step), val.csv (one row per validation), and
// curves.png, a plot of both drawn with OpenCV.
//
// log.csv columns: step (optimiser steps done), loss, metric (training batch: MVS mean absolute
// relative depth error of the final prediction, stereo EPE in px), lr, grad_norm (before clipping),
// seconds (wall time of the step), elapsed (total training seconds so far).
// val.csv columns: step, then the task's two figures (MVS: abs_rel, within_1pct; stereo: epe, bad3),
// seconds (wall time of the validation).
#pragma once

#include <string>
#include <vector>

namespace igev::training {

struct StepRecord {
  int64_t step = 0;
  double loss = 0, metric = 0, lr = 0, grad_norm = 0, seconds = 0, elapsed = 0;
};

struct ValRecord {
  int64_t step = 0;
  double error = 0, rate = 0, seconds = 0;  // ValFigures
};

class TrainLog {
 public:
  // Opens (or creates) the logs under `dir`. Existing rows with step > `resume_step` are dropped
  // (a resumed run rewrites what the interrupted one logged after its checkpoint).
  // metric_name / val_error / val_rate name the columns.
  TrainLog(const std::string& dir, int64_t resume_step, std::string metric_name, std::string val_error,
           std::string val_rate);

  void Add(const StepRecord& r);
  void Add(const ValRecord& r);
  // Rewrites log.csv, val.csv (atomically) and curves.png.
  void Flush() const;

  const std::vector<StepRecord>& steps() const { return steps_; }
  const std::vector<ValRecord>& validations() const { return vals_; }

 private:
  std::string dir_, metric_name_, val_error_, val_rate_;
  std::vector<StepRecord> steps_;
  std::vector<ValRecord> vals_;
};

// Draws the loss (raw and smoothed, log scale) and metric curves over steps, plus the validation
// figures, into a PNG (atomic).
void PlotCurves(const std::string& path, const std::vector<StepRecord>& steps, const std::vector<ValRecord>& vals,
                const std::string& metric_name, const std::string& val_error, const std::string& val_rate);

}  // namespace igev::training
