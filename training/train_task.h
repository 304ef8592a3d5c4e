// The interface between the generic training loop (trainer.cc) and a network's task
// (mvs/training/mvs_task.cc, stereo/training/stereo_task.cc): building the network, loading a batch,
// the forward + loss, and the validation figures. Also used by the tests to run single steps.
#pragma once

#include <torch/torch.h>

#include <algorithm>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "training/trainer.h"

namespace igev::training {

struct StepOutput {
  torch::Tensor loss;   // 0-d float32, differentiable
  double metric = 0;    // the training batch figure (MVS abs-rel, stereo EPE) of the final prediction
};

// One step's loaded, augmented and collated batch (the task's own tensors, already on its device).
// The loop only hands it from LoadBatch to ForwardBatch, so each task defines what it holds.
struct TrainBatch {
  virtual ~TrainBatch() = default;
};

// The two figures a validation reports, named by the task (val_error_name, val_rate_name).
struct ValFigures {
  double error = 0;    // MVS: abs_rel; stereo: EPE
  double rate = 0;     // MVS: share of pixels within 1% of the depth (0-1); stereo: bad-3 (%)
  int samples = 0;
};

class TrainTask {
 public:
  virtual ~TrainTask() = default;
  virtual torch::nn::Module& net() = 0;
  // "igev_mvs" / "igev_stereo".
  virtual std::string name() const = 0;
  virtual int64_t train_size() const = 0;  // 0 without a training set (evaluation only)
  // module.train() plus the task's BatchNorm policy (stereo: freeze_bn).
  virtual void SetTrainMode() = 0;
  // Loads the batch of samples `indices` with the training randomisation drawn from
  // Rng::For(seed, step, slot). It reads only const state, so the loop may call it on a loader thread
  // while the step before computes (TrainOptions.prefetch); the batch is the same either way.
  virtual std::unique_ptr<TrainBatch> LoadBatch(const std::vector<int64_t>& indices, uint64_t seed,
                                                int64_t step) const = 0;
  // Forward + loss of a batch from LoadBatch (under bf16 autocast if enabled).
  virtual StepOutput ForwardBatch(const TrainBatch& batch) = 0;
  // Both in turn (the tests' single steps).
  StepOutput Forward(const std::vector<int64_t>& indices, uint64_t seed, int64_t step) {
    return ForwardBatch(*LoadBatch(indices, seed, step));
  }
  // Evaluates the held-out set (eval mode, no grad); samples <= 0 means all.
  virtual ValFigures Validate(int samples, int iterations) = 0;
  // Column names of the training metric and the two validation figures.
  virtual std::string metric_name() const = 0;
  virtual std::string val_error_name() const = 0;
  virtual std::string val_rate_name() const = 0;
};

// The device TrainOptions.device names; throws igev::Error for a bad or unavailable one.
torch::Device TrainDevice(const TrainOptions& options);

// The validation loop both tasks share: `evaluate(index)` for `samples` indices spread evenly over
// a held-out set of `set_size` (all of it when samples <= 0), with `net` in eval mode at
// `iterations` GRU iterations and no grad; the training iteration count comes back afterwards,
// also when `evaluate` throws. `Net` is a module holder with set_iterations (IGEVMVS, IGEVStereo).
template <class Net, class Evaluate>
void ForEachValidationSample(Net& net, int64_t set_size, int samples, int iterations, int train_iterations,
                             Evaluate&& evaluate) {
  const int64_t n = samples <= 0 ? set_size : std::min<int64_t>(samples, set_size);
  struct RestoreIterations {
    Net& net;
    int iterations;
    ~RestoreIterations() { net->set_iterations(iterations); }
  } restore{net, train_iterations};
  net->eval();
  net->set_iterations(iterations);
  torch::NoGradGuard no_grad;
  for (int64_t i = 0; i < n; ++i) evaluate(i * set_size / n);
}

}  // namespace igev::training
