// The IGEV-Stereo training task: Scene Flow / KITTI / Middlebury batches with the authors'
// augmentor, the authors' stereo loss, freeze_bn, EPE / bad-3.
#include "stereo/training/stereo_task.h"

#include <algorithm>
#include <cmath>

#include "io/base/check.h"
#include "io/base/logging.h"
#include "stereo/core/autocast.h"
#include "stereo/igev_stereo.h"
#include "stereo/training/stereo_dataset.h"
#include "training/losses.h"
#include "training/train_task.h"

namespace igev::training {

namespace {

torch::Tensor ImageTensor(const cv::Mat& rgb) {
  cv::Mat f;
  rgb.convertTo(f, CV_32FC3);
  return torch::from_blob(f.data, {f.rows, f.cols, 3}, torch::kFloat32).permute({2, 0, 1}).clone();
}

torch::Tensor MapTensor(const cv::Mat& m) {
  cv::Mat f = m.isContinuous() ? m : m.clone();
  return torch::from_blob(f.data, {1, f.rows, f.cols}, torch::kFloat32).clone();
}

struct StereoBatch : TrainBatch {
  torch::Tensor left, right;  // (B,3,H,W) 0..255
  torch::Tensor disparity;    // (B,1,H,W)
  torch::Tensor valid;        // (B,H,W)
};

StereoBatch Collate(const std::vector<StereoTrainingSample>& samples, const torch::Device& device) {
  std::vector<torch::Tensor> l, r, d, v;
  for (const StereoTrainingSample& s : samples) {
    THROW_CHECK(s.left.size() == samples[0].left.size()) << "samples of one batch must have one size (" << s.name << ")";
    l.push_back(ImageTensor(s.left));
    r.push_back(ImageTensor(s.right));
    d.push_back(MapTensor(s.disparity));
    v.push_back(MapTensor(s.valid).squeeze(0));
  }
  StereoBatch batch;
  batch.left = torch::stack(l).to(device);
  batch.right = torch::stack(r).to(device);
  batch.disparity = torch::stack(d).to(device);
  batch.valid = torch::stack(v).to(device);
  return batch;
}

class StereoTask : public TrainTask {
 public:
  StereoTask(const TrainOptions& options, const torch::Device& device) : options_(options), device_(device) {
    StereoTrainingSetOptions data;
    data.root = options.data_dir;
    data.kind = options.stereo_dataset;
    // An evaluation (eval_only) reads only the held-out set.
    if (!options.eval_only) {
      train_ = std::make_unique<StereoTrainingSet>(data);
      LOG_INFO << "Stereo training set " << options.data_dir << " (" << data.kind << "): " << train_->size() << " pairs";
    }
    augment_.crop_height = options.crop_height > 0 ? options.crop_height : 320;
    augment_.crop_width = options.crop_width > 0 ? options.crop_width : 736;
    augment_.photometric = options.color_jitter;
    if (train_ && train_->sparse()) {
      // SparseFlowAugmentor: ColorJitter(0.3, 0.3, saturation, hue 0.3/3.14), symmetric, spatial 0.8.
      augment_.sparse = true;
      augment_.jitter.brightness = augment_.jitter.contrast = 0.3;
      augment_.jitter.hue = 0.3 / 3.14;
      augment_.spatial_prob = 0.8;
      augment_.yjitter = false;
    }
    if (!options.val_data_dir.empty()) {
      StereoTrainingSetOptions val = data;
      val.root = options.val_data_dir;
      val.split = "";
      val_ = std::make_unique<StereoTrainingSet>(val);
      LOG_INFO << "Stereo validation set " << options.val_data_dir << ": " << val_->size() << " pairs";
    }
    stereo::IGEVStereoOptions net_options;
    net_options.iterations = options.iterations;
    net_options.max_disp = 192;
    net_ = stereo::IGEVStereo(net_options);
    net_->to(device_);
  }

  torch::nn::Module& net() override { return *net_; }
  std::string name() const override { return "igev_stereo"; }
  int64_t train_size() const override { return train_ ? train_->size() : 0; }
  std::string metric_name() const override { return "epe"; }
  std::string val_error_name() const override { return "epe"; }
  std::string val_rate_name() const override { return "bad3_pct"; }

  // train_stereo.py: model.train(); model.module.freeze_bn() puts every BatchNorm2d in eval mode
  // (running statistics used and not updated; affine parameters still trained). BatchNorm3d trains.
  void SetTrainMode() override {
    net_->train(true);
    if (!options_.freeze_bn) return;
    for (const auto& m : net_->modules(/*include_self=*/false)) {
      if (m->as<torch::nn::BatchNorm2d>() != nullptr) m->eval();
    }
  }

  std::unique_ptr<TrainBatch> LoadBatch(const std::vector<int64_t>& indices, uint64_t seed,
                                        int64_t step) const override {
    std::vector<StereoTrainingSample> samples;
    for (size_t slot = 0; slot < indices.size(); ++slot) {
      Rng rng = Rng::For(seed, static_cast<uint64_t>(step), slot);
      StereoTrainingSample s = train_->Load(indices[slot]);
      AugmentStereo(augment_, rng, &s);
      samples.push_back(std::move(s));
    }
    return std::make_unique<StereoBatch>(Collate(samples, device_));
  }

  StepOutput ForwardBatch(const TrainBatch& loaded) override {
    const StereoBatch& batch = dynamic_cast<const StereoBatch&>(loaded);
    stereo::IGEVStereoOutput out;
    {
      core::AutocastScope autocast(options_.bf16, device_);
      out = net_->forward(batch.left, batch.right, /*test_mode=*/false);
    }
    StepOutput result;
    result.loss = StereoSequenceLoss(out.init_disparity, out.disparities, batch.disparity, batch.valid, 0.9,
                                     options_.max_disp);
    {
      torch::NoGradGuard no_grad;
      const torch::Tensor sel =
          (batch.valid.unsqueeze(1) >= 0.5).logical_and(batch.disparity.abs() < options_.max_disp);
      const torch::Tensor err = (out.disparities.back().detach().to(torch::kFloat32) - batch.disparity).abs();
      result.metric = sel.any().item<bool>() ? err.masked_select(sel).mean().item<double>() : 0.0;
    }
    return result;
  }

  // evaluate_stereo.py validate_sceneflow: valid >= 0.5 and |gt| < 192; EPE = mean over images of
  // each image's mean error; bad-3 = % of error > 3 px pooled over all valid pixels.
  ValFigures Validate(int samples, int iterations) override {
    ValFigures figures;
    if (!val_) return figures;
    double epe = 0, bad = 0, pixels = 0;
    ForEachValidationSample(net_, val_->size(), samples, iterations, options_.iterations, [&](int64_t index) {
      const StereoBatch batch = Collate({val_->Load(index)}, device_);
      stereo::IGEVStereoOutput out;
      {
        core::AutocastScope autocast(options_.bf16, device_);
        out = net_->forward(batch.left, batch.right, /*test_mode=*/true);
      }
      const torch::Tensor sel = (batch.valid.unsqueeze(1) >= 0.5).logical_and(batch.disparity.abs() < 192);
      if (!sel.any().item<bool>()) return;
      const torch::Tensor err = (out.disparity.to(torch::kFloat32) - batch.disparity).abs().masked_select(sel);
      epe += err.mean().item<double>();
      bad += (err > 3.0).sum().item<double>();
      pixels += static_cast<double>(err.numel());
      ++figures.samples;
    });
    if (figures.samples > 0) {
      figures.error = epe / figures.samples;
      figures.rate = 100.0 * bad / pixels;
    }
    return figures;
  }

 private:
  TrainOptions options_;
  torch::Device device_;
  StereoAugmentOptions augment_;
  std::unique_ptr<StereoTrainingSet> train_, val_;
  stereo::IGEVStereo net_{nullptr};
};

}  // namespace

std::unique_ptr<TrainTask> MakeStereoTask(const TrainOptions& options) {
  return std::make_unique<StereoTask>(options, TrainDevice(options));
}

}  // namespace igev::training
