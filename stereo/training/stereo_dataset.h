// Stereo training data (IGEV-Stereo core/stereo_datasets.py and RAFT-Stereo's augmentor), torch-free.
//
// Layouts (../shared/docs/igev_reference.md section 7), each read through StereoDataset:
//   sceneflow   every <...>/frames_<pass>/<split>/.../left/<f>.png under root (FlyingThings3D,
//               Monkaa and Driving alike, and `igev_synth --kind stereo`); right image = the path with
//               /left/ -> /right/; disparity = frames_<pass> -> disparity, .png -> .pfm (positive
//               left disparity; a 3-channel PFM's first channel); valid = |d| < 512.
//   kitti       root/training/image_2/*_10.png + image_3 + disp_occ_0 (KITTI 2015) and/or
//               root/training/colored_0/*_10.png + colored_1 + disp_occ (KITTI 2012); disparity =
//               16-bit PNG / 256, valid = d > 0 (sparse).
//   middlebury  root/<scene>/im0.png, im1.png, disp0GT.pfm (any depth of folders below root);
//               valid = finite d < 512, and mask0nocc.png == 255 where that file exists.
#pragma once

#include <opencv2/core.hpp>

#include <string>
#include <vector>

#include "training/augment.h"
#include "training/random.h"

namespace igev::training {

struct StereoSample {
  cv::Mat left, right;  // CV_8UC3 RGB
  cv::Mat disparity;    // CV_32FC1, positive, pixels of `left`
  cv::Mat valid;        // CV_32FC1 0/1
  std::string name;
};

// The augmentor of train_stereo.py (FlowAugmentor for dense, SparseFlowAugmentor for sparse GT).
struct StereoAugmentOptions {
  int crop_height = 320;           // train_stereo.py --image_size 320 736
  int crop_width = 736;
  double min_scale = -0.2;         // scale = 2^U(min_scale, max_scale)
  double max_scale = 0.4;
  double stretch_prob = 0.8;       // dense only: x and y stretched independently by 2^U(-s, s)
  double max_stretch = 0.2;
  double spatial_prob = 1.0;       // dense 1.0, sparse 0.8: probability of the resize
  bool yjitter = true;             // dense: right crop moved by randint(-2, 2) rows
  bool photometric = true;
  ColorJitterOptions jitter;       // dense: brightness/contrast 0.4, saturation [0, 1.4], hue 0.5/pi
  double asymmetric_prob = 0.2;    // dense: jitter left and right independently with this probability
  double eraser_prob = 0.5;        // 1-2 rectangles of 50-99 px on the right image, filled with its mean
  bool sparse = false;             // sparse GT (KITTI): splat resize, margins y 20 / x 50, no y-jitter

  StereoAugmentOptions();
  void Check() const;
};

// Applies the augmentation in place (sizes change to the crop).
void AugmentStereo(const StereoAugmentOptions& options, Rng& rng, StereoSample* sample);

// Resizes sparse disparity by splatting each valid pixel to its rounded scaled position (RAFT-Stereo
// resize_sparse_flow_map), multiplying the disparity by fx.
void ResizeSparseDisparity(const cv::Mat& disparity, const cv::Mat& valid, double fx, double fy, cv::Mat* out_disp,
                           cv::Mat* out_valid);

struct StereoDatasetOptions {
  std::string root;
  std::string kind = "sceneflow";  // sceneflow | kitti | middlebury
  std::string pass = "finalpass";  // sceneflow: frames_finalpass (stereo_datasets.py) or cleanpass
  std::string split = "TRAIN";     // sceneflow split folder; "" = any
  void Check() const;
};

class StereoDataset {
 public:
  // Lists the samples; throws igev::DataError naming the root if none is found.
  explicit StereoDataset(const StereoDatasetOptions& options);
  int64_t size() const { return static_cast<int64_t>(left_.size()); }
  bool sparse() const { return options_.kind == "kitti"; }
  // Reads sample `index` (no augmentation). Throws DataError naming the file on a bad file.
  StereoSample Load(int64_t index) const;

 private:
  StereoDatasetOptions options_;
  std::vector<std::string> left_, right_, disparity_;
};

}  // namespace igev::training
