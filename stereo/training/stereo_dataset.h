// Stereo training data (IGEV-Stereo core/stereo_datasets.py and RAFT-Stereo's augmentor), torch-free.
//
// Layouts (../shared/docs/igev_reference.md section 7) and ground truth are read by the benchmarks'
// readers (io/stereo_datasets.h, where each layout is documented):
//   sceneflow   frames_<pass>/<split>/.../left/<f>.png under root (FlyingThings3D, Monkaa and Driving
//               alike, and `igev_synth --kind stereo`); valid = |d| < 512. Frames without a right
//               image or disparity yet are skipped.
//   kitti       KITTI 2015 and/or 2012 training folders; valid = d > 0 (sparse).
//   middlebury  MiddEval3 scene folders (root/<scene>/ or root/training{Q,H,F}/<scene>/);
//               valid = finite d < 512, and mask0nocc.png == 255 where that file exists.
#pragma once

#include <opencv2/core.hpp>

#include <string>
#include <vector>

#include "io/stereo_datasets.h"
#include "training/augment.h"
#include "training/random.h"

namespace igev::training {

struct StereoTrainingSample {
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
void AugmentStereo(const StereoAugmentOptions& options, Rng& rng, StereoTrainingSample* sample);

// Resizes sparse disparity by splatting each valid pixel to its rounded scaled position (RAFT-Stereo
// resize_sparse_flow_map), multiplying the disparity by fx.
void ResizeSparseDisparity(const cv::Mat& disparity, const cv::Mat& valid, double fx, double fy, cv::Mat* out_disp,
                           cv::Mat* out_valid);

struct StereoTrainingSetOptions {
  std::string root;
  std::string kind = "sceneflow";  // sceneflow | kitti | middlebury
  std::string pass = "finalpass";  // sceneflow: frames_finalpass (stereo_datasets.py) or cleanpass
  std::string split = "TRAIN";     // sceneflow split folder; "" = any
  void Check() const;
};

class StereoTrainingSet {
 public:
  // Lists the samples; throws igev::DataError naming the root if none is found.
  explicit StereoTrainingSet(const StereoTrainingSetOptions& options);
  int64_t size() const { return static_cast<int64_t>(samples_.size()); }
  bool sparse() const { return options_.kind == "kitti"; }
  // Reads sample `index` (no augmentation). Throws DataError naming the file on a bad file.
  StereoTrainingSample Load(int64_t index) const;

 private:
  StereoTrainingSetOptions options_;
  std::vector<io::StereoSampleInfo> samples_;
};

}  // namespace igev::training
