// igev_train: trains IGEV-MVS or IGEV-Stereo in C++ (training/trainer.h), and exports
// checkpoints for shipping.
//
//   igev_train mvs --data synth_mvs --out runs/mvs --val-data synth_mvs_val --steps 20000
//       --batch 2 --crop 256x320 --iters 8 --checkpoint-every 50 --val-every 500 --threads 2
//   igev_train mvs ... --resume auto        # continue from the latest checkpoint in --out
//   igev_train stereo --data synth_stereo --out runs/stereo --crop 160x320 --iters 6
//   igev_train mvs --eval --init-weights data/models/igev_mvs.ckpt --val-data synth_mvs_val
//       --val-samples 0 --val-iters 32     # held-out figures of a model (no training set needed)
//   igev_train export --in runs/mvs/checkpoints/step_0020000.ckpt --out data/models/igev_mvs.ckpt --fp16
//   igev_train average --in a.ckpt b.ckpt --weights 0.5 0.5 --out soup.ckpt --fp16
// Checkpoints are in the authors' format ({'model': {'module.' + name: tensor}}): their Python
// evaluate_mvs.py / evaluate_stereo.py loads them. SIGINT / SIGTERM stop after the current step with
// a checkpoint.
#include <CLI/CLI.hpp>

#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include "apps/app_util.h"
#include "io/base/check.h"
#include "mvs/training/mvs_task.h"
#include "stereo/training/stereo_task.h"
#include "training/trainer.h"

namespace {

void ParseCrop(const std::string& text, int* height, int* width) {
  if (text.empty()) return;
  const size_t x = text.find('x');
  THROW_CHECK(x != std::string::npos) << "--crop must be HxW (e.g. 256x320), got '" << text << "'";
  *height = std::stoi(text.substr(0, x));
  *width = std::stoi(text.substr(x + 1));
}

void AddTrainOptions(CLI::App* cmd, igev::training::TrainOptions* o, std::string* crop, std::string* schedule) {
  cmd->add_option("--data", o->data_dir, "training data root; required unless --eval (which does not read it)");
  cmd->add_option("--out", o->output_dir, "output folder (checkpoints/, log.csv, val.csv, curves.png); required unless --eval");
  cmd->add_option("--val-data", o->val_data_dir, "held-out set in the same layout (validation)");
  cmd->add_option("--resume", o->resume, "checkpoint to resume from (its .optim.pt/.json beside it), or 'auto'");
  cmd->add_option("--init-weights", o->init_weights, "start from these weights with a fresh optimiser");
  cmd->add_option("--warm-start", o->warm_start,
                  "copy the tensors of this checkpoint whose names and shapes match (e.g. the shipped MVS "
                  "model into a stereo net), fresh optimiser; with --init-weights, over those weights");
  cmd->add_option("--warm-start-prefixes", o->warm_start_prefixes,
                  "only names starting with these (e.g. feature. stem_2. stem_4.); default all matching");
  cmd->add_option("--steps", o->steps, "optimiser steps in total")->check(CLI::PositiveNumber);
  cmd->add_option("--run-steps", o->run_steps, "stop this invocation after this many steps (same schedule)");
  cmd->add_option("--batch", o->batch_size, "batch size")->check(CLI::PositiveNumber);
  cmd->add_option("--crop", *crop, "training crop HxW, multiples of 32 (mvs: default full images; stereo: 320x736)");
  cmd->add_option("--iters", o->iterations, "GRU iterations in training (authors: 22)")->check(CLI::PositiveNumber);
  cmd->add_option("--val-iters", o->val_iterations, "GRU iterations at validation (authors: 32)");
  cmd->add_option("--lr", o->lr, "max learning rate of the one-cycle schedule (authors: 2e-4)");
  cmd->add_option("--weight-decay", o->weight_decay, "AdamW weight decay (authors: 1e-5)");
  cmd->add_option("--clip", o->clip_norm, "gradient norm clip (authors: 1.0)");
  cmd->add_option("--lr-schedule", *schedule,
                  "step (one-cycle per step, default) | epoch (per epoch, as train_mvs.py's code) | constant");
  cmd->add_option("--schedule-steps", o->schedule_steps, "one-cycle total_steps (default steps + 100)");
  cmd->add_option("--checkpoint-every", o->checkpoint_every, "steps between checkpoints");
  cmd->add_option("--keep-checkpoints", o->keep_checkpoints, "checkpoints kept (0 = all)");
  cmd->add_option("--val-every", o->val_every, "steps between validations (0 = never)");
  cmd->add_option("--val-samples", o->val_samples, "held-out samples per validation");
  cmd->add_option("--device", o->device, "cpu | cuda | cuda:N");
  cmd->add_option("--threads", o->threads, "intra-op threads (0 = all cores)");
  cmd->add_flag("--bf16", o->bf16, "bfloat16 autocast of the forward pass");
  cmd->add_flag("!--no-prefetch", o->prefetch,
                "load each batch in the step that uses it (default: the next batch loads on a second "
                "thread during the step)");
  cmd->add_option("--seed", o->seed, "random seed (data order, augmentation, initial weights)");
  cmd->add_option("--log-every", o->log_every, "steps between progress lines");
  cmd->add_flag("--eval", o->eval_only,
                "no training: evaluate --init-weights (or --resume) on --val-data (--val-samples, 0 = all)");
}

}  // namespace

int main(int argc, char** argv) {
  using namespace igev::training;
  CLI::App app{"Train IGEV-MVS / IGEV-Stereo (the authors' losses, AdamW, one-cycle LR, augmentations)"};
  app.require_subcommand(1);
  TrainOptions mvs_options, stereo_options;
  std::string mvs_crop, stereo_crop, mvs_schedule = "step", stereo_schedule = "step";
  CLI::App* mvs = app.add_subcommand("mvs", "train IGEV-MVS on the DTU training layout");
  AddTrainOptions(mvs, &mvs_options, &mvs_crop, &mvs_schedule);
  mvs->add_option("--views", mvs_options.num_views, "views per sample (authors: 5)");
  mvs->add_option("--intrinsics-scale", mvs_options.intrinsics_scale,
                  "factor of K rows 0-1 in the cam files (DTU / igev_synth default: 4)");
  mvs->add_option("--list", mvs_options.list_file, "scan list file (default: scans.txt or all scans)");
  mvs->add_option("--lights", mvs_options.lights, "light indices to use (default: all present)");
  mvs->add_flag("!--no-robust", mvs_options.robust, "no random source views / depth scale");
  mvs->add_option("--range-widening", mvs_options.max_range_widening,
                  "widen each sample's depth range in inverse depth by up to this share of its span on each "
                  "side (default 0: the cam file's range, as the authors)")
      ->check(CLI::NonNegativeNumber);
  std::vector<double> mvs_zoom;
  mvs->add_option("--zoom", mvs_zoom,
                  "MIN MAX: shrink each training sample by a log-uniform factor in [MIN, MAX] (<= 1) before the "
                  "crop, as far as the crop fits: smaller disparities, sharper pixels (default 1 1: off)")
      ->expected(2)
      ->check(CLI::Range(0.05, 1.0));
  mvs->add_flag("!--no-jitter", mvs_options.color_jitter, "no colour jitter");

  CLI::App* stereo = app.add_subcommand("stereo", "train IGEV-Stereo (Scene Flow / KITTI / Middlebury layouts)");
  AddTrainOptions(stereo, &stereo_options, &stereo_crop, &stereo_schedule);
  stereo->add_option("--dataset", stereo_options.stereo_dataset, "sceneflow | kitti | middlebury");
  stereo->add_flag("!--no-freeze-bn", stereo_options.freeze_bn, "train BatchNorm2d statistics too");
  stereo->add_flag("!--no-jitter", stereo_options.color_jitter, "no photometric / eraser augmentation");
  stereo->add_option("--max-disp", stereo_options.max_disp, "loss mask |gt| < max_disp (authors: 192)");

  std::string export_in, export_out;
  bool fp16 = false;
  CLI::App* exp = app.add_subcommand("export", "copy a checkpoint, optionally with float16 storage (for shipping)");
  exp->add_option("--in", export_in, "checkpoint")->required();
  exp->add_option("--out", export_out, "output checkpoint")->required();
  exp->add_flag("--fp16", fp16, "store floating tensors as float16");
  double export_input_scale = 0;
  exp->add_option("--input-scale", export_input_scale,
                  "store the input scale the model is best run at (igev_stereo applies it without --scale)")
      ->check(CLI::Range(0.01, 4.0));
  std::vector<std::string> average_in;
  std::vector<double> average_weights;
  std::string average_out;
  bool average_fp16 = false;
  CLI::App* avg = app.add_subcommand("average", "write the weighted mean of checkpoints of one network");
  avg->add_option("--in", average_in, "checkpoints (two or more)")->required()->expected(2, 64);
  avg->add_option("--weights", average_weights, "one weight per checkpoint (default equal; normalised)");
  avg->add_option("--out", average_out, "output checkpoint")->required();
  avg->add_flag("--fp16", average_fp16, "store floating tensors as float16");
  CLI11_PARSE(app, argc, argv);
  if (mvs_zoom.size() == 2) {
    mvs_options.min_zoom = std::min(mvs_zoom[0], mvs_zoom[1]);
    mvs_options.max_zoom = std::max(mvs_zoom[0], mvs_zoom[1]);
  }
  return igev::apps::RunReportingErrors("igev_train", [&] {
    if (*exp) {
      igev::ckpt::InferenceDefaults defaults;
      if (export_input_scale > 0) defaults.emplace_back("input_scale", export_input_scale);
      ExportCheckpoint(export_in, export_out, fp16, defaults);
      return EXIT_SUCCESS;
    }
    if (*avg) {
      AverageCheckpoints(average_in, average_weights, average_out, average_fp16);
      return EXIT_SUCCESS;
    }
    const bool is_mvs = static_cast<bool>(*mvs);
    TrainOptions o = is_mvs ? mvs_options : stereo_options;
    o.kind = is_mvs ? TrainKind::kMvs : TrainKind::kStereo;
    ParseCrop(is_mvs ? mvs_crop : stereo_crop, &o.crop_height, &o.crop_width);
    o.lr_schedule = ParseLrScheduleMode(is_mvs ? mvs_schedule : stereo_schedule);
    std::string missing;
    if (o.eval_only) {
      if (o.val_data_dir.empty()) missing = "--eval needs --val-data (the held-out set)";
    } else if (o.data_dir.empty()) {
      missing = "--data is required unless --eval";
    } else if (o.output_dir.empty()) {
      missing = "--out is required unless --eval";
    }
    if (!missing.empty()) throw igev::Error(std::string(is_mvs ? "mvs" : "stereo") + ": " + missing);
    const TrainSummary s = RunTraining(o, is_mvs ? MakeMvsTask : MakeStereoTask);
    if (o.eval_only) {
      std::cout << s.val_error_name << " " << s.val_error << "\n"
                << s.val_rate_name << " " << s.val_rate << "\nsamples " << s.val_count << "\n";
      return EXIT_SUCCESS;
    }
    std::cout << "steps " << s.first_step << " -> " << s.last_step << ", " << s.steps_per_hour
              << " steps/hour, last loss " << s.last_loss << ", checkpoint " << s.last_checkpoint << "\n";
    return EXIT_SUCCESS;
  });
}
