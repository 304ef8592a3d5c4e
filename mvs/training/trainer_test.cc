// The trainer on a tiny synthetic DTU-layout set (igev_synthetic): a few steps on a fixed sample
// reduce the loss, a checkpoint written by the trainer loads back strictly and bit-exactly (and its
// fp16 export loads exactly as float16-rounded values; evaluating it needs no training set), and a
// run resumed from a checkpoint reproduces the uninterrupted run's next step (weights and optimiser
// state bit-identical); averaged checkpoints are the weighted mean of their inputs.
#include <torch/torch.h>

#include <gtest/gtest.h>

#include <cmath>

#include <opencv2/imgproc.hpp>

#include <filesystem>
#include <fstream>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "synthetic/datasets.h"
#include "mvs/igev_mvs.h"
#include "mvs/training/dtu_dataset.h"
#include "mvs/training/mvs_task.h"
#include "training/random.h"
#include "training/optimizer.h"
#include "training/train_task.h"
#include "training/trainer.h"
#include "stereo/core/runtime.h"
#include "stereo/core/state_dict.h"
#include "tests/testing.h"

namespace igev::training {
namespace {

// 2 scans x 5 views at 128x96, one light (rendered once per test binary).
const std::string& TinyMvsSet() {
  static const std::string dir = [] {
    const std::string d = testing::CreateTestDir("tiny_mvs");
    synthetic::MvsSetOptions o;
    o.output_dir = d;
    o.num_scenes = 2;
    o.num_views = 5;
    o.width = 128;
    o.height = 96;
    o.num_lights = 1;
    o.seed = 11;
    o.render.num_threads = 2;
    synthetic::GenerateMvsSet(o);
    return d;
  }();
  return dir;
}

TrainOptions TinyOptions(const std::string& out) {
  TrainOptions o;
  o.kind = TrainKind::kMvs;
  o.data_dir = TinyMvsSet();
  o.output_dir = out;
  o.steps = 3;
  o.batch_size = 1;
  o.iterations = 2;
  o.num_views = 3;
  o.checkpoint_every = 1;
  o.keep_checkpoints = 0;
  o.val_every = 0;
  o.threads = 2;
  o.seed = 5;
  return o;
}

std::map<std::string, torch::Tensor> AsMap(const core::NamedTorchTensors& tensors) {
  std::map<std::string, torch::Tensor> m;
  for (const auto& [n, t] : tensors) m[n] = t;
  return m;
}

core::NamedTorchTensors AsNamed(const std::map<std::string, torch::Tensor>& m) {
  return core::NamedTorchTensors(m.begin(), m.end());
}

void ExpectBitEqual(const core::NamedTorchTensors& a, const core::NamedTorchTensors& b, const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  const auto mb = AsMap(b);
  for (const auto& [name, t] : a) {
    ASSERT_TRUE(mb.count(name)) << what << ": " << name << " missing";
    EXPECT_TRUE(torch::equal(t, mb.at(name))) << what << ": " << name << " differs";
  }
}

// The zoom-out resizes what the same draws give without it: images INTER_AREA, depth and mask
// nearest to the pixel centre (at 1/2, ties go to the lower source pixel), K with the cv::resize pixel-centre mapping; depths are unchanged, so
// a pixel's ray meets the same point; a crop larger than max_zoom allows gets the smallest zoom
// that fits; validation samples are never zoomed.
TEST(DtuDataset, ZoomOutResizesTheSameSampleConsistently) {
  DtuTrainOptions plain;
  plain.root = TinyMvsSet();
  plain.num_views = 3;
  plain.color_jitter = false;
  DtuTrainOptions zoomed = plain;
  zoomed.min_zoom = zoomed.max_zoom = 0.5;
  const DtuTrainDataset a(plain), b(zoomed);
  Rng ra(7), rb(7);
  const MvsSample full = a.Load(1, &ra), half = b.Load(1, &rb);
  ASSERT_EQ(full.images.size(), half.images.size());
  EXPECT_EQ(half.images[0].size(), cv::Size(64, 48));
  EXPECT_EQ(half.depth_min, full.depth_min);
  EXPECT_EQ(half.depth_max, full.depth_max);
  for (size_t i = 0; i < full.images.size(); ++i) {
    cv::Mat expected;
    cv::resize(full.images[i], expected, cv::Size(64, 48), 0, 0, cv::INTER_AREA);
    EXPECT_EQ(cv::norm(expected, half.images[i], cv::NORM_INF), 0) << "view " << i;
    EXPECT_NEAR(half.intrinsics[i](0, 0), 0.5 * full.intrinsics[i](0, 0), 1e-12);
    EXPECT_NEAR(half.intrinsics[i](1, 1), 0.5 * full.intrinsics[i](1, 1), 1e-12);
    EXPECT_NEAR(half.intrinsics[i](0, 2), (full.intrinsics[i](0, 2) + 0.5) * 0.5 - 0.5, 1e-12);
    EXPECT_NEAR(half.intrinsics[i](1, 2), (full.intrinsics[i](1, 2) + 0.5) * 0.5 - 0.5, 1e-12);
    EXPECT_TRUE(half.extrinsics[i].isApprox(full.extrinsics[i]));
  }
  for (int y = 0; y < 48; ++y) {
    for (int x = 0; x < 64; ++x) {
      ASSERT_EQ(half.depth.at<float>(y, x), full.depth.at<float>(2 * y, 2 * x)) << x << "," << y;
      ASSERT_EQ(half.mask.at<float>(y, x), full.mask.at<float>(2 * y, 2 * x)) << x << "," << y;
    }
  }
  // A 64x96 crop needs at least 96/96 = 1 of the height: no zoom at all.
  DtuTrainOptions tall = zoomed;
  tall.crop_height = 96;
  tall.crop_width = 64;
  Rng rc(7);
  EXPECT_EQ(DtuTrainDataset(tall).Load(1, &rc).images[0].size(), cv::Size(64, 96));
  // Validation (no rng): full size.
  EXPECT_EQ(b.Load(1, nullptr).images[0].size(), cv::Size(128, 96));
}

TEST(Trainer, StepsOnAFixedSampleReduceTheLoss) {
  core::SetNumThreads(2);
  torch::manual_seed(0);
  TrainOptions o = TinyOptions(testing::CreateTestDir("fixed_sample"));
  o.robust = false;
  o.color_jitter = false;
  std::unique_ptr<TrainTask> task = MakeMvsTask(o);
  AdamWOptions adam;
  adam.lr = 5e-4;
  AdamW optimizer(UniqueNamedParameters(task->net()), adam);
  std::vector<double> losses;
  for (int step = 0; step < 6; ++step) {
    task->SetTrainMode();
    StepOutput out = task->Forward({0}, o.seed, step);
    optimizer.ZeroGrad();
    out.loss.backward();
    ClipGradNorm(optimizer.parameters(), 1.0);
    optimizer.Step();
    losses.push_back(out.loss.item<double>());
  }
  EXPECT_LT(losses.back(), 0.8 * losses.front()) << "loss " << losses.front() << " -> " << losses.back();
}

// bfloat16 CPU autocast trains (LibTorch 1.13 has no bf16 CPU backward of hardtanh, so ReLU6 runs
// as clamp there) and its first loss, before any update, stays close to float32's.
TEST(Trainer, Bf16AutocastOnCpuTrainsLikeFloat32) {
  TrainOptions fp32 = TinyOptions(testing::CreateTestDir("fp32_step"));
  fp32.steps = 1;
  TrainOptions bf16 = TinyOptions(testing::CreateTestDir("bf16_step"));
  bf16.steps = 1;
  bf16.bf16 = true;
  const TrainSummary a = RunTraining(fp32, MakeMvsTask);
  const TrainSummary b = RunTraining(bf16, MakeMvsTask);
  ASSERT_EQ(b.last_step, 1);
  ASSERT_TRUE(std::isfinite(b.last_loss));
  EXPECT_NEAR(b.last_loss, a.last_loss, 0.1 * a.last_loss);
  EXPECT_NE(b.last_loss, a.last_loss) << "the bf16 run did not run in bfloat16";
}

TEST(Trainer, CheckpointLoadsBackStrictlyAndBitExactly) {
  const std::string out = testing::CreateTestDir("ckpt");
  TrainOptions o = TinyOptions(out);
  o.steps = 1;
  const TrainSummary s = RunTraining(o, MakeMvsTask);
  ASSERT_EQ(s.last_step, 1);
  const std::string ckpt = FindLatestCheckpoint(out);
  ASSERT_EQ(ckpt, JoinPath(out, "checkpoints/step_0000001.ckpt"));
  ASSERT_TRUE(FileExists(JoinPath(out, "log.csv")));
  ASSERT_TRUE(FileExists(JoinPath(out, "curves.png")));
  const core::NamedTorchTensors file = core::LoadCheckpoint(ckpt, "module.");
  mvs::IGEVMVS net;
  core::LoadStateDictStrict(*net, file, ckpt);
  ExpectBitEqual(core::ModuleStateDict(*net), file, "reloaded module");
  // Every key carries the authors' 'module.' prefix.
  for (const auto& [name, t] : core::LoadCheckpoint(ckpt, "")) EXPECT_EQ(name.rfind("module.", 0), 0u) << name;
  // Training changed the weights away from a fresh initialisation with the same seed.
  torch::manual_seed(o.seed);
  mvs::IGEVMVS fresh;
  EXPECT_FALSE(torch::equal(fresh->conv_hidden_1->weight, net->conv_hidden_1->weight));
  // fp16 export: loads strictly, every float tensor equals the float16 rounding of the original.
  const std::string half = JoinPath(out, "half.ckpt");
  ExportCheckpoint(ckpt, half, /*fp16=*/true);
  mvs::IGEVMVS net16;
  core::LoadStateDictStrict(*net16, core::LoadCheckpoint(half, "module."), half);
  const auto m16 = AsMap(core::ModuleStateDict(*net16));
  for (const auto& [name, t] : file) {
    const torch::Tensor expected = t.is_floating_point() ? t.to(torch::kFloat16).to(t.scalar_type()) : t;
    EXPECT_TRUE(torch::equal(m16.at(name), expected)) << name;
  }
  EXPECT_LT(std::filesystem::file_size(half), std::filesystem::file_size(ckpt) * 0.55);

  // Evaluating the checkpoint reads only the held-out set: the figures are the same with a training
  // set named and without one, and training without one is refused.
  TrainOptions e = TinyOptions("");
  e.eval_only = true;
  e.init_weights = ckpt;
  e.val_data_dir = TinyMvsSet();
  e.val_samples = 0;
  e.val_iterations = 2;
  const TrainSummary with_training_set = RunTraining(e, MakeMvsTask);
  e.data_dir = "";
  const TrainSummary alone = RunTraining(e, MakeMvsTask);
  EXPECT_EQ(alone.val_count, 10);  // 2 scans x 5 reference views, one light
  EXPECT_EQ(alone.val_count, with_training_set.val_count);
  EXPECT_GT(alone.val_error, 0.0);
  EXPECT_NEAR(alone.val_error, with_training_set.val_error, 1e-9 * with_training_set.val_error);
  EXPECT_NEAR(alone.val_rate, with_training_set.val_rate, 1e-9);
  e.eval_only = false;
  e.output_dir = out;
  EXPECT_THROW(RunTraining(e, MakeMvsTask), Error);
}

TEST(Trainer, ResumeReproducesTheNextStep) {
  const std::string straight = testing::CreateTestDir("straight");
  const std::string resumed = testing::CreateTestDir("resumed");
  TrainOptions a = TinyOptions(straight);
  a.steps = 3;
  RunTraining(a, MakeMvsTask);
  TrainOptions b = TinyOptions(resumed);
  b.steps = 3;  // the same schedule; this invocation stops after 2 steps
  b.run_steps = 2;
  RunTraining(b, MakeMvsTask);
  b.run_steps = 0;
  b.resume = "auto";
  const TrainSummary s = RunTraining(b, MakeMvsTask);
  EXPECT_EQ(s.first_step, 2);
  EXPECT_EQ(s.last_step, 3);
  const std::string ca = JoinPath(straight, "checkpoints/step_0000003"), cb = JoinPath(resumed, "checkpoints/step_0000003");
  ExpectBitEqual(core::LoadCheckpoint(ca + ".ckpt", ""), core::LoadCheckpoint(cb + ".ckpt", ""), "weights at step 3");
  ExpectBitEqual(AsNamed(core::LoadTensorFile(ca + ".optim.pt")), AsNamed(core::LoadTensorFile(cb + ".optim.pt")),
                 "optimizer state at step 3");
  // The logs agree on the resumed step's loss, and hold each step once.
  auto last_line = [](const std::string& path, int* rows) {
    std::ifstream in(path);
    std::string line, last;
    *rows = 0;
    while (std::getline(in, line)) last = line, ++*rows;
    return last;
  };
  int ra = 0, rb = 0;
  EXPECT_EQ(last_line(JoinPath(straight, "log.csv"), &ra).substr(0, 20),
            last_line(JoinPath(resumed, "log.csv"), &rb).substr(0, 20));
  EXPECT_EQ(ra, 4);
  EXPECT_EQ(rb, 4);
}

// Loading the next batch on a second thread (the default) trains exactly what loading each batch in
// its own step does: the batches come from per-step seeds, not from the order threads run in.
TEST(Trainer, PrefetchedBatchesTrainBitExactlyLikeInlineOnes) {
  const std::string prefetched = testing::CreateTestDir("prefetched");
  const std::string inline_loaded = testing::CreateTestDir("inline_loaded");
  TrainOptions a = TinyOptions(prefetched);
  ASSERT_TRUE(a.prefetch) << "prefetch is the default";
  TrainOptions b = TinyOptions(inline_loaded);
  b.prefetch = false;
  const TrainSummary sa = RunTraining(a, MakeMvsTask), sb = RunTraining(b, MakeMvsTask);
  ASSERT_EQ(sa.last_step, 3);
  ASSERT_EQ(sb.last_step, 3);
  EXPECT_EQ(sa.last_loss, sb.last_loss);
  ExpectBitEqual(core::LoadCheckpoint(JoinPath(prefetched, "checkpoints/step_0000003.ckpt"), ""),
                 core::LoadCheckpoint(JoinPath(inline_loaded, "checkpoints/step_0000003.ckpt"), ""),
                 "weights at step 3");
}

TEST(Trainer, AverageIsTheWeightedMeanOfCheckpoints) {
  const std::string dir = testing::CreateTestDir("average");
  const std::string a_path = JoinPath(dir, "a.ckpt"), b_path = JoinPath(dir, "b.ckpt");
  torch::manual_seed(1);
  mvs::IGEVMVS a;
  torch::manual_seed(2);
  mvs::IGEVMVS b;
  int counters = 0;
  {
    torch::NoGradGuard no_grad;
    for (auto& buffer : a->named_buffers()) {
      if (buffer.value().is_floating_point()) continue;
      buffer.value().fill_(7);  // differs from the second network's 0
      ++counters;
    }
  }
  ASSERT_GT(counters, 0) << "the network has no integer buffer to check";
  core::SaveCheckpoint(a_path, *a, "module.", "model");
  core::SaveCheckpoint(b_path, *b, "module.", "model");
  const std::string mean_path = JoinPath(dir, "mean.ckpt");
  AverageCheckpoints({a_path, b_path}, {1.0, 3.0}, mean_path, /*fp16=*/false);
  mvs::IGEVMVS mean;
  core::LoadStateDictStrict(*mean, core::LoadCheckpoint(mean_path, "module."), mean_path);
  const auto ma = AsMap(core::ModuleStateDict(*a)), mb = AsMap(core::ModuleStateDict(*b));
  int differing = 0;
  for (const auto& [name, t] : core::ModuleStateDict(*mean)) {
    if (!t.is_floating_point()) {
      EXPECT_TRUE(torch::equal(t, ma.at(name))) << name << ": integer buffers come from the first file";
      continue;
    }
    const torch::Tensor expected =
        (ma.at(name).to(torch::kFloat64) * 0.25 + mb.at(name).to(torch::kFloat64) * 0.75).to(torch::kFloat32);
    EXPECT_TRUE(torch::equal(t, expected)) << name;
    if (!torch::equal(ma.at(name), mb.at(name))) ++differing;
  }
  EXPECT_GT(differing, 100) << "the two seeds should give different weights";
  // A checkpoint of another network is refused, naming the file.
  const std::string other = JoinPath(dir, "other.ckpt");
  torch::nn::Linear linear(2, 2);
  core::SaveCheckpoint(other, *linear, "module.", "model");
  try {
    AverageCheckpoints({a_path, other}, {}, JoinPath(dir, "bad.ckpt"), false);
    ADD_FAILURE() << "no error for checkpoints of different networks";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find(other), std::string::npos) << e.what();
  }
  EXPECT_FALSE(FileExists(JoinPath(dir, "bad.ckpt")));
}

}  // namespace
}  // namespace igev::training
