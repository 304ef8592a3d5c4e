// The DTU training layout that IGEV-MVS's datasets/dtu_yao.py reads (the real DTU training set of
// MVSNet and the synthetic sets of `igev_synth --kind mvs`, through the same reader), torch-free.
//
// Layout under `root` (../shared/docs/igev_reference.md section 6):
//   Cameras_1/pair.txt                       view pairs shared by all scans (DTU: 49 views, 10 sources);
//                                            Cameras_1/{scan}_train/pair.txt, if present, overrides it
//   Cameras_1/{scan}_train/{vid:08d}_cam.txt extrinsic (world->camera 4x4), K, depth line whose first
//                                            token is depth_min and last token depth_max; K rows 0-1
//                                            are multiplied by `intrinsics_scale` (DTU's K is for
//                                            160x128, dtu_yao.py multiplies by 4 for 640x512)
//   Rectified/{scan}_train/rect_{vid+1:03d}_{light}_r5000.png  8-bit RGB, lights 0..6
//   Depths_raw/{scan}/depth_map_{vid:04d}.pfm                  GT depth of the reference view
//   Depths_raw/{scan}/depth_visual_{vid:04d}.png               mask, valid where > 10
// Depth maps of the image's size are used as they are; larger ones are treated as dtu_yao.py's
// prepare_img does with DTU's 1600x1200 maps: nearest downsampling by 2 (every second pixel), then
// a centre crop to the image size. The mask gets the same treatment; without a mask file, depth > 0.
// Scans: the names in `list_file` (one per line, as lists/dtu/train.txt), else root/scans.txt (the
// synthetic sets write it), else every Rectified/*_train folder. One sample per (scan, light,
// reference view with >= num_views - 1 sources), in that order (dtu_yao.py's build_list).
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <string>
#include <vector>

#include "training/augment.h"
#include "training/random.h"

namespace igev::training {

struct DtuTrainOptions {
  std::string root;
  std::string list_file;             // scan names, one per line ("" = scans.txt or all scans)
  std::string cameras_folder = "Cameras_1";
  std::string depth_folder = "Depths_raw";
  int num_views = 5;                 // train_mvs.py --nviews 5 (reference + 4 sources)
  // DTU's 7 lightings; lights without files are an error. Empty: the lights l = 0..63 whose
  // rect_*_{l}_r5000.png exist for the first scan's first reference view.
  std::vector<int> lights = {0, 1, 2, 3, 4, 5, 6};
  double intrinsics_scale = 4.0;     // dtu_yao.py: intrinsics[:2, :] *= 4
  float mask_threshold = 10;         // depth_visual > 10
  // Training randomisation (dtu_yao.py robust_train): random num_views - 1 of the listed sources and
  // a scale s ~ U(min_scale, max_scale) of translation, depth range and GT depth.
  bool robust = true;
  double min_scale = 0.8;
  double max_scale = 1.25;
  // Depth-range widening (not in the authors' code): the sampled range of a robust sample grows in
  // inverse depth by U(0, w) x its inverse-depth span on each side (the far end at most to a quarter
  // of its inverse depth), so the network sees ranges wider than the scene, as a user's (from sparse
  // points, or a guess) are. 0 = the cam file's range, as the authors.
  double max_range_widening = 0;
  // Random zoom-out (not in the authors' code): before the crop, a robust sample is resized by
  // z ~ log-U(min_zoom, max_zoom) <= 1 (images INTER_AREA, depth and mask nearest, K with it), as
  // far as the crop still fits. It makes disparities smaller and the images as sharp per pixel as
  // real low-resolution photos, which renders at the training size are not. 1, 1 = off.
  double min_zoom = 1;
  double max_zoom = 1;
  bool color_jitter = true;          // ColorJitter(brightness 0.5, contrast 0.5) per image
  ColorJitterOptions jitter = MvsColorJitter();
  // Random crop (not in the authors' code; for speed): crop_height x crop_width pixels at an offset
  // that is a multiple of 4 (the network's 1/4 grid stays aligned), K shifted accordingly. 0 = none.
  // Both must be multiples of 32.
  int crop_height = 0;
  int crop_width = 0;

  void Check() const;
};

// One training sample. Images are RGB uint8 (after jitter), all of one size W x H; K is for that
// size; extrinsics world->camera (translation already scaled); depth/mask of the reference view.
struct MvsSample {
  std::vector<cv::Mat> images;                   // CV_8UC3, reference first
  std::vector<Eigen::Matrix3d> intrinsics;       // per view, pixel units of `images`
  std::vector<Eigen::Matrix4d> extrinsics;       // per view, world->camera
  double depth_min = 0, depth_max = 0;           // of the reference view, scaled
  cv::Mat depth;                                 // CV_32FC1, scaled, 0 where unknown
  cv::Mat mask;                                  // CV_32FC1, 1 = valid
  double scale = 1;                              // the depth scale s applied
  std::string name;                              // "scan3/light2/view7" for logs
};

class DtuTrainDataset {
 public:
  // Indexes the layout (reads pair files; image and depth files are read per sample). Throws
  // igev::DataError naming the file on a missing or malformed file.
  explicit DtuTrainDataset(const DtuTrainOptions& options);

  int64_t size() const { return static_cast<int64_t>(samples_.size()); }
  const std::vector<std::string>& scans() const { return scans_; }
  const DtuTrainOptions& options() const { return options_; }

  // Loads sample `index`. With `rng` the training randomisation applies (robust view choice and
  // scale, colour jitter, random crop, as enabled in the options); with nullptr the sample is the
  // validation one (first num_views - 1 sources, s = 1, no jitter, centred crop if cropping).
  MvsSample Load(int64_t index, Rng* rng) const;

 private:
  // The random zoom-out of DtuTrainOptions.min_zoom/max_zoom, applied before the crop.
  void ZoomOut(Rng& rng, MvsSample* sample) const;
  struct Entry {
    int scan = 0;
    int light = 0;
    int ref = 0;
    std::vector<int> sources;
  };
  std::string ImagePath(const std::string& scan, int vid, int light) const;
  DtuTrainOptions options_;
  std::vector<std::string> scans_;
  std::vector<Entry> samples_;
};

// dtu_yao.py prepare_img generalised: a map of the image's size is returned as is; a larger one is
// subsampled by 2 (pixel (2x, 2y), cv2 INTER_NEAREST) and centre-cropped to width x height.
// Throws DataError naming `source` if the size fits neither.
cv::Mat PrepareGroundTruthMap(const cv::Mat& map, int width, int height, const std::string& source);

}  // namespace igev::training
