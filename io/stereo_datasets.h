// Readers for the stereo benchmarks' ground truth and folder layouts (no LibTorch), used by the
// evaluation (eval/stereo_metrics_run.h) and by stereo training (stereo/training/stereo_dataset.h). Every reader
// returns disparity as CV_32FC1 in pixels of the stored resolution, NaN where the GT is unknown, plus
// an 8-bit mask (255 = usable); they throw igev::DataError naming the file for a missing, unreadable
// or inconsistent input. Images and PFM decoding go through igev_io.
//
// Layouts and encodings (../shared/data/README.md, the benchmarks' own pages, core/stereo_datasets.py):
//   Scene Flow   <root>/frames_{finalpass,cleanpass}/<...>/left/<n>.png, right: 'left' -> 'right';
//                GT <root>/disparity/<...>/left/<n>.pfm: PFM float32, positive; channel 0 of a
//                3-channel PFM. Usable where |d| < 512 (readDispSceneFlow's valid). No occlusion mask.
//                Without <root>/frames_<pass>, every frames_<pass> folder below root is read (the
//                authors' FlyingThings3D/, Monkaa/, Driving/ under one root).
//   KITTI 2015   <training>/image_2/<f>_10.png (left), image_3/ (right), disp_occ_0/ (GT, all
//                pixels), disp_noc_0/ (GT, non-occluded; optional). KITTI 2012: colored_0/,
//                colored_1/, disp_occ/, disp_noc/. GT: 16-bit PNG, d = value / 256, 0 = no GT.
//                <training> is the root itself, root/training, root/data_scene_flow/training or
//                root/data_stereo_flow/training (2012 and 2015 may sit under one root, as the
//                authors' KITTI class mixes them).
//   Middlebury 2014 (MiddEval3) <root>/<scene>/ or <root>/training{Q,H,F}/<scene>/: im0.png (left),
//                im1.png (right), disp0GT.pfm (PFM, inf = unknown), mask0nocc.png (255
//                non-occluded, 128 occluded, 0 no GT; required by default, as the authors assert),
//                calib.txt (ReadBenchmarkCalib; ndisp bounds the disparity).
//   Middlebury 2001/2003 ("v2", Scharstein & Szeliski) <root>/<scene>/imL.png, imR.png,
//                groundtruth.png (8-bit, d = value / scale, 0 = unknown), info.txt (line 1 scale,
//                line 2 ndisp, the search range: venus's GT reaches 19.125 px with ndisp 19, so
//                max_disparity = ndisp), nonocc.png / all.png (255 = evaluate;
//                "all" drops the unreliable border, "nonocc" also the occlusions). Palette PNGs
//                are expanded by ReadImageGray.
//   Middlebury 2005/2006 <root>/<scene>/view1.png (left), view5.png (right), disp1.png (8-bit,
//                0 = unknown): the stored value is the FULL-size disparity, so at half size
//                d = value / 2, at third size value / 3 (the shared data is half size). No masks.
//   ETH3D two-view <root>/<scene>/{im0,im1}.png + disp0GT.pfm (or disp0.pfm), or the benchmark's
//                split layout <root>/two_view_training/<scene>/{im0,im1}.png with the GT in
//                <root>/two_view_training_gt/<scene>/disp0GT.pfm. PFM, inf = unknown;
//                mask0nocc.png next to the GT (255 = non-occluded) when present. (MiddEval3 scene
//                folders use the same files, so they also read as ETH3D; only the protocol differs.)
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include "io/middlebury_calib.h"

namespace igev::io {

enum class StereoDataset { kKitti, kMiddlebury2014, kMiddlebury2001, kEth3d, kSceneFlow };

// "kitti", "middlebury2014", "middlebury2001" (the 2001-2006 PNG sets), "eth3d", "sceneflow".
std::string StereoDatasetName(StereoDataset dataset);
// Inverse of StereoDatasetName; throws igev::Error listing the known names.
StereoDataset ParseStereoDataset(const std::string& name);

// How a pair's GT file encodes disparity.
enum class StereoGtFormat {
  kPfm,          // float32 PFM; non-finite = unknown
  kSceneFlowPfm, // float32 PFM; unknown where |d| >= 512
  kPng16,        // KITTI 16-bit PNG: d = value / gt_scale (256), 0 = unknown
  kPng8,         // Middlebury 8-bit PNG: d = value / gt_scale, 0 = unknown
};

// Where one pair's files are (paths only; LoadStereoSample reads them).
struct StereoSampleInfo {
  std::string name;        // unique, file-name safe id: "Adirondack", "kitti2015_000000_10", ...
  std::string left_path;   // left (reference) image
  std::string right_path;  // right image
  std::string gt_path;     // disparity of the left view ("all" GT)
  StereoGtFormat gt_format = StereoGtFormat::kPfm;
  double gt_scale = 1;     // disparity = stored value / gt_scale (PNG formats)
  // Optional extras ("" = none): KITTI disp_noc GT, a non-occlusion mask (Middlebury 2014
  // mask0nocc, v2 nonocc, ETH3D mask0nocc: 255 = non-occluded), the v2 "all" mask.
  std::string gt_noc_path;
  std::string nonocc_mask_path;
  std::string all_mask_path;
  std::string calib_path;  // calib.txt or info.txt, when the dataset has one
  // Largest disparity the dataset promises for this pair (Middlebury ndisp − 1, ...); 0 = unknown.
  double max_disparity = 0;
};

// A loaded pair: GT and masks (the images are read by the caller).
struct StereoSample {
  StereoSampleInfo info;
  cv::Mat gt;      // CV_32FC1, NaN where unknown (or outside the "all" mask)
  cv::Mat valid;   // CV_8UC1, 255 where gt is usable (the "all" region)
  cv::Mat nonocc;  // CV_8UC1, 255 on non-occluded pixels; empty when the dataset has no mask
};

struct StereoDatasetOptions {
  // Scene Flow image pass: "frames_finalpass" (the authors' choice) or "frames_cleanpass"; empty
  // takes finalpass when present, else cleanpass.
  std::string sceneflow_pass;
  // Scene Flow split folder below the pass (TRAIN or TEST); empty takes every frame.
  std::string sceneflow_split;
  // Scene Flow frames without a right image or disparity (still being written) are skipped with a
  // warning instead of failing the listing.
  bool skip_incomplete = false;
  // MiddEval3 split folder (trainingQ/H/F) tried when the root has no scene folders itself.
  std::string middlebury_split = "Q";
  // Middlebury 2005/2006 GT divisor; 0 derives it from the image width (stored values are
  // full-size disparities: width >= 1000 full size -> 1, >= 550 half -> 2, else third -> 3).
  double middlebury2005_scale = 0;
  // Missing Middlebury 2014 mask0nocc.png / v2 nonocc.png and all.png is an error (the authors
  // assert mask0nocc exists); false evaluates such pairs on "all" only.
  bool require_masks = true;

  void Check() const;
};

// Lists the pairs of a dataset folder, sorted by name. Throws igev::DataError naming the root when
// it does not exist or holds no pair of the layout, and for a pair with a missing file.
std::vector<StereoSampleInfo> ListStereoSamples(StereoDataset dataset, const std::string& root,
                                                const StereoDatasetOptions& options = {});

// Reads a pair's GT and masks and checks them against each other and the left image's size.
StereoSample LoadStereoSample(const StereoSampleInfo& info);

// --- Single-file readers -------------------------------------------------------------------------

// KITTI 16-bit PNG (d = value / 256, 0 = no GT) -> CV_32FC1 with NaN for no GT.
cv::Mat ReadKittiDisparity(const std::string& path);
// 8-bit Middlebury PNG (d = value / scale, 0 = unknown) -> CV_32FC1 with NaN for unknown.
cv::Mat ReadMiddleburyPngDisparity(const std::string& path, double scale);
// PFM disparity (channel 0 of a 3-channel file); values with |d| >= invalid_at (or non-finite)
// become NaN. Middlebury / ETH3D: invalid_at = inf; Scene Flow: 512.
cv::Mat ReadPfmDisparity(const std::string& path, float invalid_at);
// 8-bit mask PNG (palette expanded), checked to be `size` when size is not empty.
cv::Mat ReadMaskPng(const std::string& path, cv::Size size = {});

// A benchmark's Middlebury 2014 / ETH3D calib.txt: ReadMiddleburyCalib (io/middlebury_calib.h, where
// the format is documented), which also requires width, height and ndisp here, because the layouts
// need the image size and the disparity bound: DataError naming the file when one is missing.
MiddleburyCalib ReadBenchmarkCalib(const std::string& path);
MiddleburyCalib ReadBenchmarkCalib(std::istream& in, const std::string& source);

// Middlebury v2 info.txt: line 1 the GT scale (disparity = value / scale), line 2 ndisp.
struct MiddleburyV2Info {
  double scale = 0;
  int ndisp = 0;
};
MiddleburyV2Info ReadMiddleburyV2Info(const std::string& path);
MiddleburyV2Info ReadMiddleburyV2Info(std::istream& in, const std::string& source);

}  // namespace igev::io
