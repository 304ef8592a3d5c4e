// Reference (ground-truth) cameras of the benchmarks, read into one common form, and the rule that
// matches them to a reconstruction's images by name.
//
// Formats:
//  * Middlebury MVS `<dataset>_par.txt` (Seitz et al. 2006): first token the number of images N,
//    then N records of 22 whitespace-separated tokens:
//      name  k11 k12 k13 k21 k22 k23 k31 k32 k33  r11 r12 ... r33  t1 t2 t3
//    K row-major, R row-major world-to-camera, t world-to-camera; the projection is P = K [R | t],
//    so the camera centre is -R^T t.
//  * Strecha et al. 2008 `<image>.camera` (one file per image, e.g. `0000.png.camera`):
//      3 lines  K (3x3, row-major)
//      1 line   3 radial distortion values (read, not used)
//      3 lines  R, camera-to-world (its transpose is the world-to-camera rotation)
//      1 line   C, the camera centre in world coordinates
//      1 line   width height
//    A folder of them is read as a set; the image name is the file name without ".camera".
//  * DTU / MVSNet `cams/%08d_cam.txt` (io/mvsnet_io.h): world-to-camera extrinsic and K; the image
//    name is the file stem without "_cam" ("00000012").
//  * A COLMAP sparse model (io/colmap_model.h): every registered image, by its name.
//
// Name matching (MatchKey): the directory and the extension are stripped (a ".camera" suffix first,
// then one image extension), and a trailing "_cam" is dropped. Then DTU's numbering is unified:
// a stem "rect_NNN_..." (DTU's rectified images, 1-based) becomes the index NNN - 1, and an all-digit
// stem ("00000012", MVSNet's 0-based view id) becomes its integer value; so rect_013_3_r5000.png,
// 00000012.jpg and 00000012_cam.txt all match view 12. Every other stem is compared as is
// (case-sensitive): templeR0001.png matches the par entry "templeR0001.png".
#pragma once

#include <Eigen/Core>
#include <iosfwd>
#include <string>
#include <vector>

namespace igev::align {

struct ReferenceCamera {
  std::string name;                                   // image name as given by the reference
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();    // world-to-camera rotation
  Eigen::Vector3d t = Eigen::Vector3d::Zero();        // world-to-camera translation
  int width = 0, height = 0;                          // 0 where the format does not store it

  Eigen::Vector3d Center() const { return -R.transpose() * t; }
};

enum class ReferenceFormat { kAuto, kMiddleburyPar, kStrecha, kMvsnet, kColmap };
// "auto", "par", "strecha", "mvsnet", "colmap"; throws igev::Error otherwise.
ReferenceFormat ReferenceFormatFromName(const std::string& name);
std::string ReferenceFormatName(ReferenceFormat format);

// Middlebury `*_par.txt`. Throws DataError naming the source on a bad count, a short or
// non-numeric record, a rotation that is not orthonormal, or a duplicate name.
std::vector<ReferenceCamera> ReadMiddleburyPar(const std::string& path);
std::vector<ReferenceCamera> ReadMiddleburyPar(std::istream& in, const std::string& source);

// One Strecha `.camera` file; `name` becomes the camera's name. Throws DataError on missing or
// non-numeric values, a non-orthonormal R or a non-positive image size.
ReferenceCamera ReadStrechaCamera(std::istream& in, const std::string& source, const std::string& name);
// Path overload: the name is the file name without ".camera".
ReferenceCamera ReadStrechaCamera(const std::string& path);
// Every `*.camera` file in `dir`, sorted by name; DataError if there is none.
std::vector<ReferenceCamera> ReadStrechaCameraDir(const std::string& dir);

// Every `*_cam.txt` in `dir` (or in `dir`/cams, then `dir`/cams_1), sorted; DataError if none.
std::vector<ReferenceCamera> ReadMvsnetCameraDir(const std::string& dir);

// Registered images of a COLMAP model (folder or workspace, as io::ReadSparseModel accepts).
std::vector<ReferenceCamera> ReadColmapReference(const std::string& path);

// Guesses the format of `path`: a regular file -> par; a folder with *.camera -> strecha; with
// *_cam.txt (directly or in cams/ or cams_1/) -> mvsnet; with a COLMAP model -> colmap.
ReferenceFormat DetectReferenceFormat(const std::string& path);
// Reads with `format` (kAuto: DetectReferenceFormat). Throws DataError for an unrecognised path.
std::vector<ReferenceCamera> ReadReferenceCameras(const std::string& path, ReferenceFormat format = ReferenceFormat::kAuto);

// The matching key of an image or camera file name (see the rule at the top of this file).
std::string MatchKey(const std::string& name);

}  // namespace igev::align
