// The DTU / MVSNet layout used by the IGEV-MVS authors:
//   <scan>/images/%08d.jpg|png, <scan>/cams/%08d_cam.txt or <scan>/cams_1/%08d_cam.txt, <scan>/pair.txt
//
// cam.txt:
//   extrinsic
//   4 lines of 4 numbers: world-to-camera [R|t; 0 0 0 1]
//   (blank)
//   intrinsic
//   3 lines of 3 numbers: K
//   (blank)
//   depth line: "depth_min interval [num [depth_max]]" or IterMVS's "depth_min depth_max".
// IGEV reads depth_min = first token and depth_max = LAST token (so the 2-token original MVSNet
// "min interval" form would give depth_max = interval; we keep the raw tokens and expose the rule).
// pair.txt: N, then per view a line "ref_id" and a line "M src0 score0 src1 score1 ...".
#pragma once

#include <Eigen/Core>
#include <iosfwd>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace igev::io {

struct MvsnetCamera {
  Eigen::Matrix4d extrinsic = Eigen::Matrix4d::Identity();  // world-to-camera
  Eigen::Matrix3d intrinsic = Eigen::Matrix3d::Identity();  // K
  std::vector<double> depth_tokens;                         // raw numbers of the depth line
  double depth_min() const;  // first token
  double depth_max() const;  // last token (IGEV's rule)
};

MvsnetCamera ReadMvsnetCamera(const std::string& path);
MvsnetCamera ReadMvsnetCamera(std::istream& in, const std::string& source);
// Writes "depth_min depth_max" if depth_tokens is empty is not allowed; writes the tokens as given.
void WriteMvsnetCamera(const std::string& path, const MvsnetCamera& camera);
void WriteMvsnetCamera(std::ostream& out, const MvsnetCamera& camera);

struct ViewPair {
  int ref_id = 0;
  std::vector<std::pair<int, double>> sources;  // (view id, score), in file order
};

std::vector<ViewPair> ReadPairFile(const std::string& path);
std::vector<ViewPair> ReadPairFile(std::istream& in, const std::string& source);
// ReadPairFile checks the structure (counts, finite scores, unique reference ids, no self or
// repeated sources, non-negative ids). Ids index the scan's views, which the file itself cannot
// bound: this throws DataError naming `source` if any id is >= num_views.
void CheckPairIds(const std::vector<ViewPair>& pairs, int num_views, const std::string& source);
void WritePairFile(const std::string& path, const std::vector<ViewPair>& pairs);
void WritePairFile(std::ostream& out, const std::vector<ViewPair>& pairs);

// <scan>/cams/%08d_cam.txt if it exists, else <scan>/cams_1/%08d_cam.txt; throws DataError if neither.
std::string FindMvsnetCameraPath(const std::string& scan_dir, int view_id);
// <scan>/images/%08d.jpg or .png (first that exists); throws DataError if none.
std::string FindMvsnetImagePath(const std::string& scan_dir, int view_id);

// A scan in the DTU test layout (the authors' dtu_yao_eval.py and fusion): pair.txt, and the
// camera and image of every view it names.
struct MvsnetScanView {
  int id = 0;
  std::string name;         // "%08d"
  std::string camera_path;  // FindMvsnetCameraPath
  MvsnetCamera camera;
  // FindMvsnetImagePath; without require_images, <scan>/images/%08d.jpg (the authors' path) when
  // neither image exists, for the caller to report.
  std::string image_path;
};
struct MvsnetScan {
  std::string pair_path;
  std::vector<ViewPair> pairs;        // pair.txt in file order
  std::vector<MvsnetScanView> views;  // every view pair.txt names: the references in file order, then
                                      // the sources not yet listed, in file order
};
// Throws DataError naming the folder or file: no scan folder, a bad pair.txt or camera, and with
// require_images a view without an image.
MvsnetScan ReadMvsnetScan(const std::string& scan_dir, bool require_images);

}  // namespace igev::io
