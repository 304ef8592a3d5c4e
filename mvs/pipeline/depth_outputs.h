// Writing one reference view's depth estimate into the output workspace (torch-free):
//
//   <out>/depth_maps/<stem>.pfm              metric depth (z in the camera frame), float32, 0 = invalid
//   <out>/confidence_maps/<stem>.pfm         per-pixel confidence in [0, 1]
//   <out>/normal_maps/<stem>.pfm             unit normals in the camera frame (3 channels), from depth
//   <out>/cams/<stem>_cam.txt                MVSNet cam of the depth map's resolution (K scaled) with
//                                            "depth_min depth_max" on the last line
//   <out>/previews/<stem>_depth.png, <stem>_confidence.png   colourised previews (turbo)
//   <out>/stereo/depth_maps/<name>.geometric.bin, <out>/stereo/normal_maps/<name>.geometric.bin
//                                            COLMAP's dense format, so `colmap stereo_fusion` can fuse them
// <stem> is the image name with '/' replaced by '_' and its extension removed; <name> is the image
// name as COLMAP knows it. Every file is written atomically; the depth PFM is written last, so its
// presence marks the view as done (resume).
#pragma once

#include <Eigen/Core>
#include <string>

#include <opencv2/core.hpp>

namespace igev::mvs {

struct ViewOutputPaths {
  std::string depth_pfm, confidence_pfm, normal_pfm, cam_txt, depth_png, confidence_png, colmap_depth_bin,
      colmap_normal_bin;
};

std::string ViewStem(const std::string& image_name);
ViewOutputPaths MakeViewOutputPaths(const std::string& out_dir, const std::string& image_name);

// Unit normals (CV_32FC3, camera frame, facing the camera) from a depth map and its K, by central
// differences of the back-projected points; pixels whose neighbours are invalid or differ in depth by
// more than `max_relative_jump` get (0, 0, 0).
cv::Mat NormalsFromDepth(const cv::Mat& depth, const Eigen::Matrix3d& K, double max_relative_jump = 0.05);

// Removes the temporaries ("<stem>.tmp.<pid>.<n><ext>", io/base/file_util.h) that a killed run left
// anywhere under `out_dir`, when their process no longer exists (a live writer's are kept). Returns
// how many were removed. Called when a run starts, so a resumed workspace ends without leftovers.
int RemoveStaleTemporaries(const std::string& out_dir);

// Writes every output of one view (see the file comment). `K` is for the depth map's resolution.
void WriteViewOutputs(const ViewOutputPaths& paths, const cv::Mat& depth, const cv::Mat& confidence,
                      const Eigen::Matrix3d& K, const Eigen::Matrix4d& world_to_cam, double depth_min,
                      double depth_max);

}  // namespace igev::mvs
