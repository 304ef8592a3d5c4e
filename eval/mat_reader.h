// MATLAB MAT-file (v5, optionally zlib-compressed; v4 and v7.3 where libmatio supports them) reading
// via libmatio, and the two DTU evaluation files built on it.
//
// DTU "SampleSet" files (see ../shared/docs/formats_and_protocols.md section 1.1):
//   ObsMask/ObsMask{N}_10.mat  (N not zero-padded; "_10" is the mask margin)
//     ObsMask  logical (or any real numeric class, nonzero = observed) 3-D array d0 x d1 x d2,
//              MATLAB column-major: voxel (i, j, k) (0-based) is element i + d0 * (j + d1 * k).
//              Voxel (i, j, k) covers the point BB_min + Res * (i, j, k) (rounded to nearest).
//     BB       2 x 3 real: row 1 = min corner (x y z), row 2 = max corner, in mm.
//     Res      1 x 1 real: voxel size in mm.
//   ObsMask/Plane{N}.mat
//     P        4 x 1 (or 1 x 4) real: homogeneous plane; X is "above the table" when P'*[X;1] > 0.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

namespace igev::eval {

// One real (non-complex) numeric MAT variable converted to double, in MATLAB column-major order.
struct MatArray {
  std::string name;
  std::vector<size_t> dims;  // MATLAB dimensions (rank >= 2)
  std::vector<double> data;  // prod(dims) values, column-major
  bool is_logical = false;

  size_t numel() const;
};

// Reads the named variables of a MAT file. Throws igev::DataError naming the file when it cannot be
// opened, is not a MAT file, or lacks one of the variables (the message names the variable and lists
// the ones present), or when a variable is not a real numeric/logical array.
std::vector<MatArray> ReadMatArrays(const std::string& path, const std::vector<std::string>& names);
// Stream overload: libmatio only reads files, so the bytes are copied to a temporary file first.
std::vector<MatArray> ReadMatArrays(std::istream& in, const std::string& source,
                                    const std::vector<std::string>& names);

// The DTU observability mask of one scan.
struct DtuObsMask {
  Eigen::Vector3i dims = Eigen::Vector3i::Zero();  // grid size d0 d1 d2
  std::vector<uint8_t> mask;                       // 1 = observed, column-major (see above)
  Eigen::Vector3d bb_min = Eigen::Vector3d::Zero();  // BB row 1, mm
  Eigen::Vector3d bb_max = Eigen::Vector3d::Zero();  // BB row 2, mm
  double res = 0;                                  // voxel size, mm

  // Mask value at 0-based voxel (i, j, k); false outside the grid.
  bool At(int64_t i, int64_t j, int64_t k) const {
    if (i < 0 || j < 0 || k < 0 || i >= dims[0] || j >= dims[1] || k >= dims[2]) return false;
    return mask[static_cast<size_t>(i + int64_t{dims[0]} * (j + int64_t{dims[1]} * k))] != 0;
  }
};

// Reads ObsMask, BB and Res; validates shapes (3-D mask, 2 x 3 BB, scalar positive Res, finite).
DtuObsMask ReadDtuObsMask(const std::string& path);
DtuObsMask ReadDtuObsMask(std::istream& in, const std::string& source);

// Reads P of Plane{N}.mat as (a, b, c, d): X is above the plane when a x + b y + c z + d > 0.
Eigen::Vector4d ReadDtuPlane(const std::string& path);
Eigen::Vector4d ReadDtuPlane(std::istream& in, const std::string& source);

// Writes real double variables (and optionally logical uint8 ones) to a MAT v5 file, zlib-compressed
// when `compress`, atomically. Used by tests and the benchmark to build DTU-layout data sets.
struct MatWriteVariable {
  std::string name;
  std::vector<size_t> dims;
  std::vector<double> data;  // used when !logical
  std::vector<uint8_t> logical_data;  // used when logical
  bool logical = false;
};
void WriteMatFile(const std::string& path, const std::vector<MatWriteVariable>& variables,
                  bool compress = true);

// Writes a DtuObsMask / plane in the DTU layout (ObsMask logical, BB 2 x 3, Res 1 x 1; P 4 x 1).
void WriteDtuObsMask(const std::string& path, const DtuObsMask& obs);
void WriteDtuPlane(const std::string& path, const Eigen::Vector4d& plane);

}  // namespace igev::eval
