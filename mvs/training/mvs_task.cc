// The IGEV-MVS training task: DTU-layout batches, the authors' MVS loss, depth-error validation.
#include "mvs/training/mvs_task.h"

#include <algorithm>
#include <cmath>

#include "io/base/check.h"
#include "io/base/logging.h"
#include "mvs/igev_mvs.h"
#include "mvs/training/dtu_dataset.h"
#include "stereo/core/autocast.h"
#include "training/losses.h"
#include "training/train_task.h"

namespace igev::training {

namespace {

// A batch of MvsSamples as the network's tensors.
struct MvsBatch : TrainBatch {
  torch::Tensor images;     // (B,V,3,H,W) float32 in [-1, 1]
  torch::Tensor proj;       // (B,V,4,4) float64, level-2 projections
  torch::Tensor depth_min;  // (B,) float64
  torch::Tensor depth_max;
  torch::Tensor depth;      // (B,1,H,W) float32
  torch::Tensor mask;       // (B,1,H,W) float32
};

torch::Tensor MatToTensor(const cv::Mat& m) {
  // HxWxC (uint8 or float) -> (C,H,W) float32 copy.
  cv::Mat f;
  m.convertTo(f, CV_MAKETYPE(CV_32F, m.channels()));
  return torch::from_blob(f.data, {f.rows, f.cols, f.channels()}, torch::kFloat32).permute({2, 0, 1}).clone();
}

MvsBatch Collate(const std::vector<MvsSample>& samples, const torch::Device& device) {
  const int64_t b = static_cast<int64_t>(samples.size());
  const int64_t v = static_cast<int64_t>(samples[0].images.size());
  std::vector<torch::Tensor> images, depths, masks;
  torch::Tensor k = torch::zeros({b, v, 3, 3}, torch::kFloat64), e = torch::zeros({b, v, 4, 4}, torch::kFloat64);
  torch::Tensor dmin = torch::zeros({b}, torch::kFloat64), dmax = torch::zeros({b}, torch::kFloat64);
  auto ka = k.accessor<double, 4>();
  auto ea = e.accessor<double, 4>();
  for (int64_t i = 0; i < b; ++i) {
    const MvsSample& s = samples[i];
    THROW_CHECK(s.images.size() == static_cast<size_t>(v) && s.images[0].size() == samples[0].images[0].size())
        << "samples of one batch must have the same number of views and image size (" << s.name << ")";
    std::vector<torch::Tensor> views;
    for (int64_t j = 0; j < v; ++j) {
      views.push_back(MatToTensor(s.images[j]));
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) ka[i][j][r][c] = s.intrinsics[j](r, c);
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) ea[i][j][r][c] = s.extrinsics[j](r, c);
    }
    images.push_back(torch::stack(views));
    depths.push_back(MatToTensor(s.depth));
    masks.push_back(MatToTensor(s.mask));
    dmin[i] = s.depth_min;
    dmax[i] = s.depth_max;
  }
  MvsBatch batch;
  // dtu_yao.py: 2 * (rgb / 255) - 1.
  batch.images = (torch::stack(images) * (2.0 / 255.0) - 1.0).to(device);
  batch.proj = mvs::QuarterResolutionProjection(k, e).to(device);
  batch.depth_min = dmin.to(device);
  batch.depth_max = dmax.to(device);
  batch.depth = torch::stack(depths).to(device);
  batch.mask = torch::stack(masks).to(device);
  return batch;
}

// Mean absolute relative error and fraction within 1% per image over the mask, averaged over images.
std::pair<double, double> DepthFigures(const torch::Tensor& depth, const torch::Tensor& gt, const torch::Tensor& mask,
                                       int* counted) {
  double rel_sum = 0, within_sum = 0;
  for (int64_t i = 0; i < depth.size(0); ++i) {
    const torch::Tensor sel = (mask[i] > 0.5).logical_and(gt[i] > 0);
    if (sel.sum().item<int64_t>() == 0) continue;
    const torch::Tensor rel = ((depth[i].to(torch::kFloat32) - gt[i]).abs() / gt[i]).masked_select(sel);
    rel_sum += rel.mean().item<double>();
    within_sum += (rel < 0.01).to(torch::kFloat32).mean().item<double>();
    ++*counted;
  }
  return {rel_sum, within_sum};
}

class MvsTask : public TrainTask {
 public:
  MvsTask(const TrainOptions& options, const torch::Device& device) : options_(options), device_(device) {
    DtuTrainOptions data;
    data.root = options.data_dir;
    data.list_file = options.list_file;
    data.num_views = options.num_views;
    data.intrinsics_scale = options.intrinsics_scale;
    data.lights = options.lights;
    data.robust = options.robust;
    data.max_range_widening = options.max_range_widening;
    data.min_zoom = options.min_zoom;
    data.max_zoom = options.max_zoom;
    data.color_jitter = options.color_jitter;
    data.crop_height = options.crop_height;
    data.crop_width = options.crop_width;
    // An evaluation (eval_only) reads only the held-out set.
    if (!options.eval_only) {
      train_ = std::make_unique<DtuTrainDataset>(data);
      LOG_INFO << "MVS training set " << options.data_dir << ": " << train_->scans().size() << " scans, "
               << train_->size() << " samples";
    }
    if (!options.val_data_dir.empty()) {
      DtuTrainOptions val = data;
      val.root = options.val_data_dir;
      val.list_file = "";
      val.robust = false;
      val.color_jitter = false;
      val.crop_height = val.crop_width = 0;
      val.lights = {};  // detected; the first one present is used below
      {
        DtuTrainDataset probe(val);
        val.lights = {std::find(probe.options().lights.begin(), probe.options().lights.end(), 3) !=
                              probe.options().lights.end()
                          ? 3
                          : probe.options().lights.front()};  // one lighting (DTU's evaluation uses light 3)
      }
      val_ = std::make_unique<DtuTrainDataset>(val);
      LOG_INFO << "MVS validation set " << options.val_data_dir << ": " << val_->size() << " samples";
    }
    mvs::IGEVMVSOptions net_options;
    net_options.iterations = options.iterations;
    net_options.cost_volume = mvs::CostVolumeMode::kAuto;  // the differentiable reference under autograd
    net_ = mvs::IGEVMVS(net_options);
    net_->to(device_);
  }

  torch::nn::Module& net() override { return *net_; }
  std::string name() const override { return "igev_mvs"; }
  int64_t train_size() const override { return train_ ? train_->size() : 0; }
  // train_mvs.py: model.train(), every BatchNorm (2-D and 3-D, backbone included) on batch statistics.
  void SetTrainMode() override { net_->train(true); }
  std::string metric_name() const override { return "abs_rel"; }
  std::string val_error_name() const override { return "abs_rel"; }
  std::string val_rate_name() const override { return "within_1pct"; }

  std::unique_ptr<TrainBatch> LoadBatch(const std::vector<int64_t>& indices, uint64_t seed,
                                        int64_t step) const override {
    std::vector<MvsSample> samples;
    for (size_t slot = 0; slot < indices.size(); ++slot) {
      Rng rng = Rng::For(seed, static_cast<uint64_t>(step), slot);
      samples.push_back(train_->Load(indices[slot], &rng));
    }
    return std::make_unique<MvsBatch>(Collate(samples, device_));
  }

  StepOutput ForwardBatch(const TrainBatch& loaded) override {
    const MvsBatch& batch = dynamic_cast<const MvsBatch&>(loaded);
    mvs::IGEVMVSOutput out;
    {
      core::AutocastScope autocast(options_.bf16, device_);
      out = net_->forward(batch.images, batch.proj, batch.depth_min, batch.depth_max, /*test_mode=*/false);
    }
    StepOutput result;
    result.loss = MvsSequenceLoss(out.init_index, out.indices, batch.depth, batch.mask, batch.depth_min,
                                  batch.depth_max);
    {
      torch::NoGradGuard no_grad;
      int counted = 0;
      const torch::Tensor depth =
          mvs::IndexToDepth(out.indices.back().detach().to(torch::kFloat32), batch.depth_min, batch.depth_max);
      const auto [rel, within] = DepthFigures(depth, batch.depth, batch.mask, &counted);
      result.metric = counted > 0 ? rel / counted : 0.0;
    }
    return result;
  }

  ValFigures Validate(int samples, int iterations) override {
    ValFigures figures;
    if (!val_) return figures;
    double rel = 0, within = 0;
    ForEachValidationSample(net_, val_->size(), samples, iterations, options_.iterations, [&](int64_t index) {
      const MvsBatch batch = Collate({val_->Load(index, nullptr)}, device_);
      mvs::IGEVMVSOutput out;
      {
        core::AutocastScope autocast(options_.bf16, device_);
        out = net_->forward(batch.images, batch.proj, batch.depth_min, batch.depth_max, /*test_mode=*/true);
      }
      const auto [r, w] = DepthFigures(out.depth, batch.depth, batch.mask, &figures.samples);
      rel += r;
      within += w;
    });
    if (figures.samples > 0) {
      figures.error = rel / figures.samples;
      figures.rate = within / figures.samples;
    }
    return figures;
  }

 private:
  TrainOptions options_;
  torch::Device device_;
  std::unique_ptr<DtuTrainDataset> train_, val_;
  mvs::IGEVMVS net_{nullptr};
};

}  // namespace

std::unique_ptr<TrainTask> MakeMvsTask(const TrainOptions& options) {
  return std::make_unique<MvsTask>(options, TrainDevice(options));
}

}  // namespace igev::training
