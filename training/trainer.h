// The C++ training loop of IGEV-MVS and IGEV-Stereo (igev_train): the authors' losses, AdamW, one-cycle LR,
// gradient clipping and augmentations (../shared/docs/igev_reference.md section 9), checkpoints in
// the authors' format with exact resume, validation, CSV logs and a curve plot. torch-free header.
//
// Output folder layout:
//   checkpoints/step_{N:07d}.ckpt      weights after N optimiser steps: torch.save({'model':
//                                      {'module.' + name: tensor}}), what train_mvs.py /
//                                      train_stereo.py write and evaluate_*.py load (fp32)
//   checkpoints/step_{N:07d}.optim.pt  AdamW state ({name}.exp_avg / .exp_avg_sq / .step), plain dict
//   checkpoints/step_{N:07d}.json      step, seed, elapsed seconds, options: written last, so a
//                                      checkpoint counts only once its .json exists
//   log.csv, val.csv, curves.png       see train_log.h
// Exact resume: every random draw of step N depends only on (seed, N) (random.h), the LR on N, and
// the optimiser state is saved, so a run resumed from step N continues as the uninterrupted run
// would (same numbers up to the nondeterminism of the kernels, none on CPU at a fixed thread count).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "io/checkpoint/torch_archive.h"
#include "training/schedule.h"

namespace igev::training {

class TrainTask;  // training/train_task.h
struct TrainOptions;
// Builds a network's task: mvs/training/mvs_task.h MakeMvsTask, stereo/training/stereo_task.h
// MakeStereoTask.
using TaskFactory = std::unique_ptr<TrainTask> (*)(const TrainOptions& options);

enum class TrainKind { kMvs, kStereo };

struct TrainOptions {
  TrainKind kind = TrainKind::kMvs;
  std::string data_dir;        // MVS: DTU training layout; stereo: Scene Flow / KITTI / Middlebury root;
                               // not read with eval_only, and may be empty then
  std::string output_dir;
  std::string val_data_dir;    // held-out set (same layout); "" = no validation
  std::string resume;          // a checkpoint (.ckpt, with its .optim.pt/.json), "auto" = the latest
                               // in output_dir if any, "" = fresh start
  std::string init_weights;    // start from these weights (any checkpoint in the authors' format)
                               // with a fresh optimiser; ignored when resuming
  std::string warm_start;      // then copy the tensors of this file whose names (and shapes) match, e.g.
                               // the shipped IGEV-MVS model's feature network into IGEV-Stereo; the
                               // rest keeps init_weights' values, or its fresh initialisation without
                               // them. Ignored when resuming.
  std::vector<std::string> warm_start_prefixes;  // names to take from warm_start (empty = all matching)
  int64_t steps = 1000;        // optimiser steps in total (train_stereo.py --num_steps 200000); with
                               // schedule_steps = 0 it also sets the LR schedule's length, so keep it
                               // unchanged when resuming (or pin schedule_steps)
  int64_t run_steps = 0;       // stop this invocation after this many steps (0 = run to `steps`),
                               // with a checkpoint: training in chunks on the same schedule
  int batch_size = 2;          // train_mvs.py 6, train_stereo.py 8 (on several GPUs)
  int crop_height = 0;         // MVS: 0 = full images (train_mvs.py 512x640); stereo: 0 = 320
  int crop_width = 0;          // stereo: 0 = 736
  int iterations = 22;         // GRU iterations in training (train_*.py 22)
  double lr = 2e-4;            // max LR of the one-cycle schedule
  double weight_decay = 1e-5;
  double eps = 1e-8;
  double clip_norm = 1.0;
  LrScheduleMode lr_schedule = LrScheduleMode::kPerStep;  // see schedule.h (train_mvs.py: per epoch)
  int64_t schedule_steps = 0;  // OneCycle total_steps; 0 = steps + 100 (the authors' + 100)
  int checkpoint_every = 100;  // steps between checkpoints (one is also written at the end)
  int keep_checkpoints = 3;    // most recent checkpoints kept (0 = all)
  int val_every = 500;         // steps between validations (and one at the end); 0 = never
  int val_samples = 8;         // held-out samples per validation, evenly spaced over the set
  int val_iterations = 32;     // GRU iterations at validation (evaluate_*.py 32)
  std::string device = "cpu";  // cpu | cuda | cuda:N
  int threads = 0;             // intra-op threads (0 = all cores)
  bool bf16 = false;           // bfloat16 autocast of the network's forward (CPU: AVX512-BF16 CPUs)
  bool prefetch = true;        // load the next step's batch on a second thread while this one computes
                               // (the batches are the same as without; one more core busy)
  uint64_t seed = 666;         // train_stereo.py: torch.manual_seed(666)
  int log_every = 1;           // steps between progress lines
  bool eval_only = false;      // no training: evaluate the weights (init_weights, or resume) on
                               // val_data_dir (val_samples, 0 = all) and return the figures
  // MVS data (DtuTrainOptions).
  int num_views = 5;
  double intrinsics_scale = 4.0;
  std::string list_file;
  std::vector<int> lights;     // DTU light indices to train on (empty = all present)
  bool robust = true;
  double max_range_widening = 0;  // DtuTrainOptions.max_range_widening
  double min_zoom = 1, max_zoom = 1;  // DtuTrainOptions.min_zoom / max_zoom
  bool color_jitter = true;
  // Stereo data.
  std::string stereo_dataset = "sceneflow";  // sceneflow | kitti | middlebury
  bool freeze_bn = true;       // train_stereo.py: model.module.freeze_bn() (BatchNorm2d eval)
  int max_disp = 192;

  void Check() const;
};

struct TrainSummary {
  int64_t first_step = 0;      // steps already done when this run started (resume)
  int64_t last_step = 0;       // steps done when it stopped
  double seconds = 0;          // wall time of this run's steps
  double steps_per_hour = 0;
  double last_loss = 0;
  std::string last_checkpoint;
  bool interrupted = false;    // stopped by SIGINT / SIGTERM (a checkpoint was written)
  // The last validation's figures (MVS: abs_rel, within_1pct; stereo: epe, bad3_pct), if any.
  double val_error = 0, val_rate = 0;
  int val_count = 0;
  std::string val_error_name, val_rate_name;
};

// Runs (or resumes) training of the network make_task builds (options.kind names it in the logs);
// throws igev::Error / igev::DataError on bad options or data.
TrainSummary RunTraining(const TrainOptions& options, TaskFactory make_task);

// Converts a checkpoint in the authors' format to another one with floating tensors stored as
// float16 where that is exact enough (|x| <= 65504; others stay float32), for shipping. Loading
// converts back to float32 exactly (every float16 is a float32). `defaults` (e.g. {"input_scale", 2})
// are stored beside the state dict (io/checkpoint/torch_archive.h), with the input's own for the
// keys they do not name.
void ExportCheckpoint(const std::string& input, const std::string& output, bool fp16,
                      const ckpt::InferenceDefaults& defaults = {});

// Writes the weighted mean of checkpoints of one network (weights normalised to sum 1; empty = equal
// weights): floating tensors averaged in float64 and stored as float32 (float16 with fp16), integer
// buffers taken from the first file. Averaging the ends of fine-tuning runs from one start ("model
// soups", Wortsman et al. 2022) can beat each of them. Throws igev::DataError naming the file whose
// tensor names or shapes differ from the first's.
void AverageCheckpoints(const std::vector<std::string>& inputs, std::vector<double> weights,
                        const std::string& output, bool fp16);

// The latest complete checkpoint (one with its .json) under output_dir/checkpoints, or "".
std::string FindLatestCheckpoint(const std::string& output_dir);

}  // namespace igev::training
