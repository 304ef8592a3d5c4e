// Point clouds for the report's viewer: voxel-grid thinning to a point budget, and the compact
// binary form the page decodes (report/assets/report.js, DecodeCloud).
//
// Packed layout (little-endian), base64-encoded into a JavaScript file
//   IGEV_BLOBS["<name>"] = "<base64>";
// that the page loads with a <script> tag (file:// pages cannot fetch() local files in Chromium):
//   u16 q[3 * n]      coordinates quantised to the bounding box: x = min.x + q.x * step.x, step =
//                     (max - min) / 65535 per axis (0 on a flat axis)
//   u8  rgb[3 * n]
//   u8  scalar[n]     only when has_scalar: 0 = no value, 1..255 = value (v - 1) / 254 in [0, 1]
// So a point costs 9 or 10 bytes, 12 or 13.3 after base64. The quantisation step is 1/65535 of the
// box (about 0.15 mm for a 10 m scene), far below the voxel size of any budget that thins.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace igev::report {

struct ReportCloud {
  std::vector<Eigen::Vector3f> points;
  std::vector<std::array<uint8_t, 3>> colors;  // one per point (grey when the input has none)
  std::vector<float> scalars;                  // empty, or one per point in [0, 1], NaN = no value
  size_t input_points = 0;                     // points before thinning
  double voxel_size = 0;                       // 0 when the input was within the budget

  size_t size() const { return points.size(); }
  bool has_scalars() const { return !scalars.empty(); }
};

// A cloud with at most `budget` points. Within the budget the input is kept as is; above it, the
// points are binned on a voxel grid whose size is searched (it grows until at most `budget` voxels
// are occupied, steered by the surface law occupied ~ 1 / size^2) and each occupied voxel gives one
// point: the centroid, the mean colour and the mean of the valid scalars. Deterministic (the output
// is ordered by each voxel's first input point). `colors` and `scalars` may be empty.
ReportCloud ThinToBudget(const std::vector<Eigen::Vector3f>& points, const std::vector<std::array<uint8_t, 3>>& colors,
                         const std::vector<float>& scalars, size_t budget);

// The packed bytes of the layout above, and the metadata the page needs to decode them:
// {"count", "min": [x, y, z], "step": [x, y, z], "has_scalar", "input_points", "voxel_size"}.
std::vector<uint8_t> PackCloud(const ReportCloud& cloud, nlohmann::json* meta);

// Inverse of PackCloud, for tests: the points as decoded by the page (quantised), colours, scalars
// (quantised to 1/254; NaN for "no value").
ReportCloud UnpackCloud(const std::vector<uint8_t>& bytes, const nlohmann::json& meta);

std::string Base64Encode(const uint8_t* data, size_t size);
std::vector<uint8_t> Base64Decode(const std::string& text);  // for tests; throws igev::Error on bad input

// Writes `path` atomically as `IGEV_BLOBS["<name>"] = "<base64 of bytes>";` (with the guard that
// creates IGEV_BLOBS) and returns the file's size in bytes.
uint64_t WriteBlobScript(const std::string& path, const std::string& name, const std::vector<uint8_t>& bytes);

}  // namespace igev::report
