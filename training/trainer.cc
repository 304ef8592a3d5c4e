#include "training/trainer.h"

#include <torch/torch.h>

#include <nlohmann/json.hpp>

#include <atomic>
#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <future>
#include <iomanip>
#include <map>
#include <sstream>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/base/progress.h"
#include "io/checkpoint/torch_archive.h"
#include "training/optimizer.h"
#include "training/random.h"
#include "training/train_log.h"
#include "training/train_task.h"
#include "stereo/core/runtime.h"
#include "stereo/core/state_dict.h"

namespace igev::training {
namespace {

std::atomic<int> g_stop_signal{0};
void HandleStopSignal(int sig) { g_stop_signal.store(sig); }

// SIGINT and SIGTERM set g_stop_signal while it exists (the loop then stops with a checkpoint).
class StopSignalScope {
 public:
  StopSignalScope() {
    g_stop_signal.store(0);
    old_int_ = std::signal(SIGINT, HandleStopSignal);
    old_term_ = std::signal(SIGTERM, HandleStopSignal);
  }
  ~StopSignalScope() {
    std::signal(SIGINT, old_int_);
    std::signal(SIGTERM, old_term_);
  }
  StopSignalScope(const StopSignalScope&) = delete;
  StopSignalScope& operator=(const StopSignalScope&) = delete;

 private:
  void (*old_int_)(int) = nullptr;
  void (*old_term_)(int) = nullptr;
};

std::string CheckpointBase(const std::string& output_dir, int64_t step) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "step_%07lld", static_cast<long long>(step));
  return JoinPath(JoinPath(output_dir, "checkpoints"), buf);
}

// "<dir>/step_0000100.ckpt" -> "<dir>/step_0000100".
std::string StripCkpt(const std::string& path) {
  const std::string ext = ".ckpt";
  if (path.size() > ext.size() && path.compare(path.size() - ext.size(), ext.size(), ext) == 0) {
    return path.substr(0, path.size() - ext.size());
  }
  return path;
}

nlohmann::json OptionsJson(const TrainOptions& o) {
  nlohmann::json j;
  j["kind"] = o.kind == TrainKind::kMvs ? "mvs" : "stereo";
  j["data_dir"] = o.data_dir;
  j["val_data_dir"] = o.val_data_dir;
  j["steps"] = o.steps;
  j["batch_size"] = o.batch_size;
  j["crop"] = {o.crop_height, o.crop_width};
  j["iterations"] = o.iterations;
  j["lr"] = o.lr;
  j["weight_decay"] = o.weight_decay;
  j["eps"] = o.eps;
  j["clip_norm"] = o.clip_norm;
  j["lr_schedule"] = LrScheduleModeName(o.lr_schedule);
  j["schedule_steps"] = o.schedule_steps > 0 ? o.schedule_steps : o.steps + 100;
  j["bf16"] = o.bf16;
  if (!o.warm_start.empty()) j["warm_start"] = {{"file", o.warm_start}, {"prefixes", o.warm_start_prefixes}};
  j["seed"] = o.seed;
  j["num_views"] = o.num_views;
  j["robust"] = o.robust;
  if (o.max_range_widening > 0) j["max_range_widening"] = o.max_range_widening;
  if (o.min_zoom < 1) j["zoom"] = {o.min_zoom, o.max_zoom};
  j["color_jitter"] = o.color_jitter;
  j["stereo_dataset"] = o.stereo_dataset;
  j["freeze_bn"] = o.freeze_bn;
  return j;
}

struct ResumeState {
  int64_t step = 0;
  double elapsed = 0;
};

void SaveTrainingCheckpoint(const std::string& output_dir, int64_t step, double elapsed, const TrainOptions& options,
                            torch::nn::Module& net, const AdamW& optimizer, const std::string& task_name) {
  const std::string base = CheckpointBase(output_dir, step);
  CreateDirs(JoinPath(output_dir, "checkpoints"));
  ckpt::NamedTensors state;
  for (const auto& [name, t] : optimizer.StateTensors()) state.emplace_back(name, core::FromTorch(t));
  ckpt::WriteTensorDict(base + ".optim.pt", state);
  core::SaveCheckpoint(base + ".ckpt", net, "module.", "model");
  nlohmann::json j;
  j["network"] = task_name;
  j["step"] = step;
  j["elapsed_seconds"] = elapsed;
  j["seed"] = options.seed;
  j["checkpoint"] = base + ".ckpt";
  j["optimizer"] = base + ".optim.pt";
  j["options"] = OptionsJson(options);
  WriteFileAtomically(base + ".json", [&](std::ostream& out) { out << j.dump(2) << "\n"; }, false);
}

void PruneCheckpoints(const std::string& output_dir, int keep) {
  if (keep <= 0) return;
  const std::string dir = JoinPath(output_dir, "checkpoints");
  if (!DirExists(dir)) return;
  std::vector<std::string> bases;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string p = e.path().string();
    if (p.size() > 5 && p.substr(p.size() - 5) == ".json") bases.push_back(p.substr(0, p.size() - 5));
  }
  std::sort(bases.begin(), bases.end());
  for (size_t i = 0; i + keep < bases.size(); ++i) {
    for (const char* ext : {".json", ".ckpt", ".optim.pt"}) std::filesystem::remove(bases[i] + ext);
  }
}

torch::Device ParseDevice(const std::string& name) {
  core::CheckDeviceName(name);
  return torch::Device(name);
}

std::string Fixed(double v, int digits) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

}  // namespace

void TrainOptions::Check() const {
  THROW_CHECK(eval_only || !data_dir.empty()) << "TrainOptions.data_dir is empty (the training set; only --eval goes without)";
  THROW_CHECK(eval_only || !output_dir.empty()) << "TrainOptions.output_dir is empty";
  THROW_CHECK(!eval_only || !val_data_dir.empty()) << "TrainOptions: evaluation needs val_data_dir";
  THROW_CHECK_GE(steps, 1) << "TrainOptions.steps";
  THROW_CHECK_GE(batch_size, 1) << "TrainOptions.batch_size";
  THROW_CHECK_GE(iterations, 1) << "TrainOptions.iterations";
  THROW_CHECK_GE(val_iterations, 1) << "TrainOptions.val_iterations";
  THROW_CHECK_GT(lr, 0.0) << "TrainOptions.lr";
  THROW_CHECK_GE(weight_decay, 0.0) << "TrainOptions.weight_decay";
  THROW_CHECK_GT(clip_norm, 0.0) << "TrainOptions.clip_norm";
  THROW_CHECK_GE(checkpoint_every, 1) << "TrainOptions.checkpoint_every";
  THROW_CHECK_GE(val_every, 0) << "TrainOptions.val_every";
  THROW_CHECK_GE(log_every, 1) << "TrainOptions.log_every";
  THROW_CHECK_GE(run_steps, 0) << "TrainOptions.run_steps";
  THROW_CHECK(!eval_only || warm_start.empty())
      << "TrainOptions: evaluation needs complete weights (init_weights or resume), not a warm start";
  THROW_CHECK(warm_start_prefixes.empty() || !warm_start.empty()) << "TrainOptions: warm_start_prefixes without warm_start";
  // Measured: LibTorch 1.13's CPU backward has no bfloat16 kernel for ReLU6 (the MobileNetV2
  // backbone): "hardshrink_backward_cpu not implemented for 'BFloat16'".
  THROW_CHECK(crop_height % 32 == 0 && crop_width % 32 == 0 && crop_height >= 0 && crop_width >= 0)
      << "TrainOptions: crop " << crop_height << "x" << crop_width << " must be multiples of 32";
  THROW_CHECK(schedule_steps == 0 || schedule_steps >= steps)
      << "TrainOptions.schedule_steps (" << schedule_steps << ") must be 0 or >= steps (" << steps << ")";
}

std::string FindLatestCheckpoint(const std::string& output_dir) {
  const std::string dir = JoinPath(output_dir, "checkpoints");
  if (!DirExists(dir)) return "";
  std::string best;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string p = e.path().string();
    if (p.size() <= 5 || p.substr(p.size() - 5) != ".json") continue;
    const std::string base = p.substr(0, p.size() - 5);
    if (!FileExists(base + ".ckpt") || !FileExists(base + ".optim.pt")) continue;
    if (base > best) best = base;  // zero-padded step numbers sort by step
  }
  return best.empty() ? "" : best + ".ckpt";
}

namespace {

// Writes `tensors` as a checkpoint in the authors' format; with fp16, floating tensors are stored as
// float16 unless that overflows (those stay float32). `source` names the input in the log.
void WriteShippable(const core::NamedTorchTensors& tensors, const std::string& output, bool fp16,
                    const std::string& source, const ckpt::InferenceDefaults& defaults = {}) {
  ckpt::NamedTensors records;
  int kept_fp32 = 0;
  for (const auto& [name, t] : tensors) {
    torch::Tensor out = t;
    if (fp16 && t.is_floating_point()) {
      const torch::Tensor half = t.to(torch::kFloat16);
      if (half.isfinite().all().item<bool>()) {
        out = half;
      } else {
        ++kept_fp32;
      }
    }
    records.emplace_back(name, core::FromTorch(out));
  }
  const std::string parent = std::filesystem::path(output).parent_path().string();
  if (!parent.empty()) CreateDirs(parent);
  ckpt::WriteStateDict(output, records, "model", defaults);
  LOG_INFO << "Wrote " << records.size() << " tensors from " << source << " to " << output
           << (fp16 ? " as float16" : "") << (kept_fp32 ? " (" + std::to_string(kept_fp32) + " kept in float32)" : "");
}

}  // namespace

void ExportCheckpoint(const std::string& input, const std::string& output, bool fp16,
                      const ckpt::InferenceDefaults& defaults) {
  // The input's own defaults are kept, unless `defaults` names them anew.
  ckpt::InferenceDefaults merged = defaults;
  for (const auto& [key, value] : ckpt::ReadInferenceDefaults(input)) {
    const bool given = std::any_of(merged.begin(), merged.end(), [&](const auto& kv) { return kv.first == key; });
    if (!given) merged.emplace_back(key, value);
  }
  WriteShippable(core::LoadCheckpoint(input, ""), output, fp16, input, merged);
}

void AverageCheckpoints(const std::vector<std::string>& inputs, std::vector<double> weights,
                        const std::string& output, bool fp16) {
  THROW_CHECK(!inputs.empty()) << "AverageCheckpoints: no input checkpoint";
  if (weights.empty()) weights.assign(inputs.size(), 1.0);
  THROW_CHECK(weights.size() == inputs.size())
      << "AverageCheckpoints: " << weights.size() << " weights for " << inputs.size() << " checkpoints";
  double total = 0;
  for (double w : weights) {
    THROW_CHECK(w >= 0 && std::isfinite(w)) << "AverageCheckpoints: weight " << w << " is not >= 0";
    total += w;
  }
  THROW_CHECK(total > 0) << "AverageCheckpoints: the weights sum to 0";
  // Accumulated in float64, so that the mean of many float32 files loses no precision on the way.
  core::NamedTorchTensors mean = core::LoadCheckpoint(inputs[0], "");
  std::map<std::string, size_t> index;
  for (size_t i = 0; i < mean.size(); ++i) {
    index[mean[i].first] = i;
    if (mean[i].second.is_floating_point()) mean[i].second = mean[i].second.to(torch::kFloat64) * (weights[0] / total);
  }
  for (size_t k = 1; k < inputs.size(); ++k) {
    const core::NamedTorchTensors other = core::LoadCheckpoint(inputs[k], "");
    if (other.size() != mean.size()) {
      throw DataError(inputs[k], std::to_string(other.size()) + " tensors, but " + inputs[0] + " has " +
                      std::to_string(mean.size()) + " (checkpoints of different networks cannot be averaged)");
    }
    for (const auto& [name, t] : other) {
      const auto it = index.find(name);
      if (it == index.end()) throw DataError(inputs[k], "tensor '" + name + "' is not in " + inputs[0]);
      torch::Tensor& acc = mean[it->second].second;
      if (acc.sizes() != t.sizes()) {
        throw DataError(inputs[k], "tensor '" + name + "' has another shape than in " + inputs[0]);
      }
      // Integer buffers (BatchNorm's num_batches_tracked) are counts, not weights: the first file's stay.
      if (acc.is_floating_point()) acc += t.to(torch::kFloat64) * (weights[k] / total);
    }
  }
  // The mean is stored as float32 (as training writes), or float16 with fp16, whatever the inputs were.
  for (auto& [name, t] : mean) {
    if (t.is_floating_point()) t = t.to(torch::kFloat32);
  }
  std::string source = std::to_string(inputs.size()) + " checkpoints (" + inputs[0];
  for (size_t k = 1; k < inputs.size(); ++k) source += ", " + inputs[k];
  WriteShippable(mean, output, fp16, source + ")");
}

namespace {

// Resumes from options.resume ("auto": the latest checkpoint in output_dir, if any) with its
// optimiser state, or loads init_weights and then the warm_start tensors into a fresh run.
ResumeState ResumeOrInitialise(const TrainOptions& options, torch::nn::Module& net, AdamW* optimizer) {
  std::string resume = options.resume;
  if (resume == "auto") {
    resume = FindLatestCheckpoint(options.output_dir);
    if (resume.empty()) {
      LOG_INFO << "No checkpoint in " << options.output_dir << ": starting fresh";
    }
  }
  ResumeState state;
  if (!resume.empty()) {
    const std::string base = StripCkpt(resume);
    const std::string json_path = base + ".json";
    const nlohmann::json j = nlohmann::json::parse(ReadFileText(json_path), nullptr, /*allow_exceptions=*/false);
    if (j.is_discarded() || !j.contains("step")) THROW_DATA_ERROR(json_path) << "not a training state file";
    state.step = j["step"].get<int64_t>();
    state.elapsed = j.value("elapsed_seconds", 0.0);
    const int64_t total = options.schedule_steps > 0 ? options.schedule_steps : options.steps + 100;
    if (j.contains("options") && j["options"].value("schedule_steps", total) != total) {
      LOG_WARNING << "the LR schedule now has " << total << " steps, the checkpoint's run had "
                  << j["options"]["schedule_steps"] << ": the resumed run follows a different schedule";
    }
    if (j.contains("seed") && j["seed"].get<uint64_t>() != options.seed) {
      LOG_WARNING << "resuming with seed " << options.seed << " (the checkpoint used " << j["seed"].get<uint64_t>()
                  << "): the data order differs from the uninterrupted run";
    }
    core::LoadStateDictStrict(net, core::LoadCheckpoint(resume, "module."), resume);
    std::vector<std::pair<std::string, torch::Tensor>> optim;
    for (const auto& [name, rec] : ckpt::ReadTensorDict(base + ".optim.pt")) optim.emplace_back(name, core::ToTorch(rec));
    optimizer->LoadStateTensors(optim, base + ".optim.pt");
    LOG_INFO << "Resumed from " << resume << " at step " << state.step;
  } else {
    if (!options.init_weights.empty()) {
      core::LoadStateDictStrict(net, core::LoadCheckpoint(options.init_weights, "module."), options.init_weights);
      LOG_INFO << "Initial weights from " << options.init_weights;
    }
    if (!options.warm_start.empty()) {
      // Over the initial weights, if any: e.g. the stereo model's matching layers into the MVS model.
      const core::PartialLoad load = core::LoadStateDictMatching(
          net, core::LoadCheckpoint(options.warm_start, "module."), options.warm_start_prefixes);
      THROW_CHECK(!load.loaded.empty()) << options.warm_start << ": no tensor matches the network by name and shape";
      LOG_INFO << "Warm start from " << options.warm_start << ": " << load.loaded.size() << " tensors copied, "
               << load.skipped.size() << " of the file's selected tensors skipped (other shape or absent), "
               << load.untouched.size() << " of the network's left at "
               << (options.init_weights.empty() ? "their initialisation" : "the initial weights");
    }
  }
  return state;
}

// igev_train --eval: the held-out figures of the loaded weights, no training.
TrainSummary EvaluateOnly(const TrainOptions& options, TrainTask& task, int64_t step, TrainSummary summary) {
  Timer timer;
  const ValFigures v = task.Validate(options.val_samples, options.val_iterations);
  summary.val_error = v.error;
  summary.val_rate = v.rate;
  summary.val_count = v.samples;
  summary.first_step = summary.last_step = step;
  summary.seconds = timer.ElapsedSeconds();
  LOG_INFO << "evaluation on " << options.val_data_dir << ": " << task.val_error_name() << " " << Fixed(v.error, 5) << ", "
           << task.val_rate_name() << " " << Fixed(v.rate, 4) << " (" << v.samples << " samples, "
           << options.val_iterations << " iterations, " << FormatDuration(summary.seconds) << ")";
  return summary;
}

// The batch of step `step`: consecutive entries of its epoch's seeded permutation of the set.
std::vector<int64_t> BatchIndices(const TrainOptions& options, int64_t step, int64_t steps_per_epoch,
                                  int64_t train_size) {
  const int64_t epoch = step / steps_per_epoch, in_epoch = step % steps_per_epoch;
  const std::vector<int64_t> perm =
      Rng::For(options.seed, 0x65706f6368ULL, static_cast<uint64_t>(epoch)).Permutation(train_size);
  std::vector<int64_t> indices;
  for (int b = 0; b < options.batch_size; ++b) indices.push_back(perm[(in_epoch * options.batch_size + b) % perm.size()]);
  return indices;
}

// Forward, backward, gradient clipping and the update of one step (0-based `step`) on its batch; a non-finite
// loss or gradient norm skips the update. Fills loss, metric and grad_norm of the record; the
// caller adds the step, the learning rate and the times.
StepRecord OptimiserStep(TrainTask& task, AdamW* optimizer, const TrainBatch& batch, const TrainOptions& options,
                         int64_t step) {
  task.SetTrainMode();
  StepOutput out = task.ForwardBatch(batch);
  optimizer->ZeroGrad();
  out.loss.backward();
  StepRecord r;
  r.grad_norm = ClipGradNorm(optimizer->parameters(), options.clip_norm);
  r.loss = out.loss.item<double>();
  r.metric = out.metric;
  if (!std::isfinite(r.loss) || !std::isfinite(r.grad_norm)) {
    LOG_WARNING << "step " << step + 1 << ": non-finite loss " << r.loss << " or gradient norm " << r.grad_norm
                << ": update skipped";
  } else {
    optimizer->Step();
  }
  return r;
}

}  // namespace

torch::Device TrainDevice(const TrainOptions& options) { return ParseDevice(options.device); }

TrainSummary RunTraining(const TrainOptions& options_in, TaskFactory make_task) {
  TrainOptions options = options_in;
  options.Check();
  const int threads = core::SetNumThreads(options.threads);
  const torch::Device device = ParseDevice(options.device);
  torch::manual_seed(options.seed);  // initial weights
  LogHeading(std::string("Training ") + (options.kind == TrainKind::kMvs ? "IGEV-MVS" : "IGEV-Stereo"));
  THROW_CHECK(make_task != nullptr) << "RunTraining: no task factory";
  std::unique_ptr<TrainTask> task = make_task(options);
  torch::nn::Module& net = task->net();

  AdamWOptions adam;
  adam.lr = options.lr;
  adam.weight_decay = options.weight_decay;
  adam.eps = options.eps;
  AdamW optimizer(UniqueNamedParameters(net), adam);
  const ResumeState state = ResumeOrInitialise(options, net, &optimizer);
  net.to(device);

  TrainSummary summary;
  summary.val_error_name = task->val_error_name();
  summary.val_rate_name = task->val_rate_name();
  if (options.eval_only) return EvaluateOnly(options, *task, state.step, summary);

  OneCycleOptions cycle;
  cycle.max_lr = options.lr;
  cycle.total_steps = options.schedule_steps > 0 ? options.schedule_steps : options.steps + 100;
  const OneCycleLR schedule(cycle);
  const int64_t steps_per_epoch = std::max<int64_t>(1, task->train_size() / options.batch_size);
  LOG_INFO << "steps " << options.steps << ", batch " << options.batch_size << ", " << steps_per_epoch
           << " steps per epoch, iterations " << options.iterations << ", LR " << options.lr << " one-cycle ("
           << LrScheduleModeName(options.lr_schedule) << ", total " << cycle.total_steps << "), threads " << threads
           << ", device " << options.device << (options.bf16 ? ", bf16 autocast" : "");

  TrainLog log(options.output_dir, state.step, task->metric_name(), task->val_error_name(), task->val_rate_name());
  summary.first_step = summary.last_step = state.step;
  const StopSignalScope stop_signals;

  auto validate = [&](int64_t step) {
    if (options.val_data_dir.empty()) return;
    Timer timer;
    const ValFigures v = task->Validate(options.val_samples, options.val_iterations);
    log.Add(ValRecord{step, v.error, v.rate, timer.ElapsedSeconds()});
    summary.val_error = v.error;
    summary.val_rate = v.rate;
    summary.val_count = v.samples;
    LOG_INFO << "validation at step " << step << ": " << task->val_error_name() << " " << Fixed(v.error, 5) << ", "
             << task->val_rate_name() << " " << Fixed(v.rate, 4) << " (" << v.samples << " samples, "
             << FormatDuration(timer.ElapsedSeconds()) << ")";
  };
  auto checkpoint = [&](int64_t step, double elapsed) {
    SaveTrainingCheckpoint(options.output_dir, step, elapsed, options, net, optimizer, task->name());
    PruneCheckpoints(options.output_dir, options.keep_checkpoints);
    summary.last_checkpoint = CheckpointBase(options.output_dir, step) + ".ckpt";
    log.Flush();
  };

  Timer run_timer;
  double elapsed = state.elapsed;
  double recent = 0;  // exponential mean of the step time, for the ETA
  int64_t step = state.step;
  double last_loss = 0;
  const int64_t stop_at =
      options.run_steps > 0 ? std::min(options.steps, state.step + options.run_steps) : options.steps;
  // The batch of step s; with prefetch the next step's is loaded on a std::async thread during the
  // step (a loader's exception comes out of get() in the step that needs the batch).
  auto load = [&](int64_t s) {
    return task->LoadBatch(BatchIndices(options, s, steps_per_epoch, task->train_size()), options.seed, s);
  };
  std::future<std::unique_ptr<TrainBatch>> next;
  if (options.prefetch && step < stop_at) next = std::async(std::launch::async, load, step);
  while (step < stop_at) {
    Timer step_timer;
    const double lr = ScheduledLearningRate(schedule, options.lr_schedule, step, steps_per_epoch);
    optimizer.set_lr(lr);
    const std::unique_ptr<TrainBatch> batch = options.prefetch ? next.get() : load(step);
    if (options.prefetch && step + 1 < stop_at) next = std::async(std::launch::async, load, step + 1);
    StepRecord r = OptimiserStep(*task, &optimizer, *batch, options, step);
    ++step;
    last_loss = r.loss;
    const double seconds = step_timer.ElapsedSeconds();
    elapsed += seconds;
    recent = recent == 0 ? seconds : 0.9 * recent + 0.1 * seconds;
    r.step = step;
    r.lr = lr;
    r.seconds = seconds;
    r.elapsed = elapsed;
    log.Add(r);
    if (step % options.log_every == 0 || step == options.steps) {
      LOG_INFO << "step " << step << "/" << options.steps << " loss " << Fixed(r.loss, 4) << " " << task->metric_name()
               << " " << Fixed(r.metric, 4) << " lr " << std::setprecision(3) << lr << " |g| "
               << Fixed(r.grad_norm, 2) << " " << Fixed(seconds, 1) << " s/step, ETA "
               << FormatDuration(recent * static_cast<double>(options.steps - step));
    }
    const bool stop = g_stop_signal.load() != 0;
    const bool val_now = options.val_every > 0 && step % options.val_every == 0;
    if (val_now) validate(step);
    if (step % options.checkpoint_every == 0 || step == stop_at || stop) {
      if (step == options.steps && options.val_every > 0 && !val_now) validate(step);
      checkpoint(step, elapsed);
    }
    if (stop) {
      LOG_WARNING << "signal " << g_stop_signal.load() << " received: stopped after step " << step
                  << " with a checkpoint";
      summary.interrupted = true;
      break;
    }
  }
  if (summary.last_checkpoint.empty() && step > state.step) checkpoint(step, elapsed);
  log.Flush();
  summary.last_step = step;
  summary.seconds = run_timer.ElapsedSeconds();
  summary.last_loss = last_loss;
  const int64_t done = step - state.step;
  summary.steps_per_hour = done > 0 ? 3600.0 * done / std::max(summary.seconds, 1e-9) : 0.0;
  LOG_INFO << "Trained " << done << " steps in " << FormatDuration(summary.seconds) << " ("
           << Fixed(summary.steps_per_hour, 1) << " steps/hour); last checkpoint " << summary.last_checkpoint;
  return summary;
}

}  // namespace igev::training
