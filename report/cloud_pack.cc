#include "report/cloud_pack.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <unordered_map>
#include <unordered_set>

#include "io/base/check.h"
#include "io/base/file_util.h"

namespace igev::report {
namespace {

constexpr std::array<uint8_t, 3> kGrey = {200, 200, 200};
// Voxel indices are packed into one 64-bit key, 21 bits per axis.
constexpr double kMaxCellsPerAxis = static_cast<double>(1 << 21) - 1;

struct Box {
  Eigen::Vector3d min = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d max = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
};

Box BoundingBox(const std::vector<Eigen::Vector3f>& points) {
  Box box;
  for (const Eigen::Vector3f& p : points) {
    box.min = box.min.cwiseMin(p.cast<double>());
    box.max = box.max.cwiseMax(p.cast<double>());
  }
  return box;
}

uint64_t VoxelKey(const Eigen::Vector3f& p, const Eigen::Vector3d& origin, double inv_size) {
  uint64_t key = 0;
  for (int a = 0; a < 3; ++a) {
    const double cell = std::floor((p[a] - origin[a]) * inv_size);
    key = (key << 21) | static_cast<uint64_t>(std::clamp(cell, 0.0, kMaxCellsPerAxis));
  }
  return key;
}

// Occupied voxels at `size`, counting stops at limit + 1 (callers only need "more than limit").
size_t CountOccupied(const std::vector<Eigen::Vector3f>& points, const Eigen::Vector3d& origin, double size,
                     size_t limit) {
  std::unordered_set<uint64_t> seen;
  seen.reserve(std::min(points.size(), limit + 1));
  const double inv = 1.0 / size;
  for (const Eigen::Vector3f& p : points) {
    seen.insert(VoxelKey(p, origin, inv));
    if (seen.size() > limit) break;
  }
  return seen.size();
}

}  // namespace

ReportCloud ThinToBudget(const std::vector<Eigen::Vector3f>& points, const std::vector<std::array<uint8_t, 3>>& colors,
                         const std::vector<float>& scalars, size_t budget) {
  THROW_CHECK(colors.empty() || colors.size() == points.size()) << colors.size() << " colours, " << points.size();
  THROW_CHECK(scalars.empty() || scalars.size() == points.size()) << scalars.size() << " scalars, " << points.size();
  THROW_CHECK_GT(budget, 0u);
  ReportCloud out;
  out.input_points = points.size();
  if (points.size() <= budget) {
    out.points = points;
    out.colors = colors.empty() ? std::vector<std::array<uint8_t, 3>>(points.size(), kGrey) : colors;
    out.scalars = scalars;
    return out;
  }
  const Box box = BoundingBox(points);
  const double extent = std::max((box.max - box.min).maxCoeff(), 1e-12);
  const double min_size = extent / kMaxCellsPerAxis;
  // Search the voxel size: `hi` is the smallest size known to fit the budget, `lo` the largest known
  // not to. Surfaces occupy ~ area / size^2 voxels, which steers the steps until both are known;
  // then bisect (geometrically). Stop once 80-100% of the budget is used.
  double lo = 0, hi = 0;
  double size = std::max(extent / std::sqrt(static_cast<double>(budget)), min_size);
  for (int iteration = 0; iteration < 24; ++iteration) {
    const size_t occupied = CountOccupied(points, box.min, size, budget);
    const double ratio = static_cast<double>(occupied) / static_cast<double>(budget);
    if (occupied > budget) {
      lo = size;
    } else {
      hi = size;
      if (ratio >= 0.8) break;
    }
    if (lo > 0 && hi > 0) {
      if (hi / lo < 1.01) break;
      size = std::sqrt(lo * hi);
    } else if (hi == 0) {
      size *= 2;  // counting stopped at budget + 1, so the ratio says nothing about how far off we are
    } else {
      size = std::max(size * std::max(0.5, std::sqrt(ratio)), min_size);
      if (size == min_size && hi == min_size) break;
    }
  }
  THROW_CHECK_GT(hi, 0.0) << "no voxel size fits " << budget << " points";
  out.voxel_size = hi;

  struct Accumulator {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Vector3d rgb = Eigen::Vector3d::Zero();
    double scalar_sum = 0;
    uint32_t count = 0, scalar_count = 0;
  };
  std::unordered_map<uint64_t, uint32_t> index;
  index.reserve(budget + 1);
  std::vector<Accumulator> voxels;
  voxels.reserve(budget);
  const double inv = 1.0 / hi;
  for (size_t i = 0; i < points.size(); ++i) {
    const auto [it, inserted] = index.emplace(VoxelKey(points[i], box.min, inv), static_cast<uint32_t>(voxels.size()));
    if (inserted) voxels.emplace_back();
    Accumulator& v = voxels[it->second];
    v.sum += points[i].cast<double>();
    const std::array<uint8_t, 3>& c = colors.empty() ? kGrey : colors[i];
    v.rgb += Eigen::Vector3d(c[0], c[1], c[2]);
    ++v.count;
    if (!scalars.empty() && std::isfinite(scalars[i])) {
      v.scalar_sum += scalars[i];
      ++v.scalar_count;
    }
  }
  THROW_CHECK_LE(voxels.size(), budget);
  out.points.reserve(voxels.size());
  out.colors.reserve(voxels.size());
  if (!scalars.empty()) out.scalars.reserve(voxels.size());
  for (const Accumulator& v : voxels) {
    out.points.push_back((v.sum / v.count).cast<float>());
    const Eigen::Vector3d rgb = (v.rgb / v.count).array().round();
    out.colors.push_back({static_cast<uint8_t>(rgb[0]), static_cast<uint8_t>(rgb[1]), static_cast<uint8_t>(rgb[2])});
    if (!scalars.empty()) {
      out.scalars.push_back(v.scalar_count > 0 ? static_cast<float>(v.scalar_sum / v.scalar_count)
                                               : std::numeric_limits<float>::quiet_NaN());
    }
  }
  return out;
}

std::vector<uint8_t> PackCloud(const ReportCloud& cloud, nlohmann::json* meta) {
  THROW_CHECK(meta != nullptr);
  const size_t n = cloud.size();
  THROW_CHECK_EQ(cloud.colors.size(), n);
  THROW_CHECK(cloud.scalars.empty() || cloud.scalars.size() == n);
  Box box = BoundingBox(cloud.points);
  if (n == 0) box.min = box.max = Eigen::Vector3d::Zero();
  const Eigen::Vector3d step = (box.max - box.min) / 65535.0;
  std::vector<uint8_t> bytes(n * (cloud.has_scalars() ? 10 : 9));
  uint8_t* q = bytes.data();
  for (const Eigen::Vector3f& p : cloud.points) {
    for (int a = 0; a < 3; ++a) {
      const double v = step[a] > 0 ? std::round((p[a] - box.min[a]) / step[a]) : 0.0;
      const uint16_t u = static_cast<uint16_t>(std::clamp(v, 0.0, 65535.0));
      *q++ = static_cast<uint8_t>(u & 0xff);
      *q++ = static_cast<uint8_t>(u >> 8);
    }
  }
  for (const auto& c : cloud.colors) {
    *q++ = c[0];
    *q++ = c[1];
    *q++ = c[2];
  }
  for (float s : cloud.scalars) {
    *q++ = std::isfinite(s) ? static_cast<uint8_t>(1 + std::lround(std::clamp(s, 0.0f, 1.0f) * 254.0f)) : 0;
  }
  THROW_CHECK(q == bytes.data() + bytes.size());
  *meta = {{"count", n},
           {"min", {box.min.x(), box.min.y(), box.min.z()}},
           {"step", {step.x(), step.y(), step.z()}},
           {"has_scalar", cloud.has_scalars()},
           {"input_points", cloud.input_points},
           {"voxel_size", cloud.voxel_size}};
  return bytes;
}

ReportCloud UnpackCloud(const std::vector<uint8_t>& bytes, const nlohmann::json& meta) {
  ReportCloud cloud;
  const size_t n = meta.at("count").get<size_t>();
  const bool has_scalar = meta.at("has_scalar").get<bool>();
  THROW_CHECK_EQ(bytes.size(), n * (has_scalar ? 10 : 9));
  const uint8_t* q = bytes.data();
  for (size_t i = 0; i < n; ++i) {
    Eigen::Vector3f p;
    for (int a = 0; a < 3; ++a) {
      const uint16_t u = static_cast<uint16_t>(q[0] | (q[1] << 8));
      q += 2;
      p[a] = static_cast<float>(meta["min"][a].get<double>() + u * meta["step"][a].get<double>());
    }
    cloud.points.push_back(p);
  }
  for (size_t i = 0; i < n; ++i, q += 3) cloud.colors.push_back({q[0], q[1], q[2]});
  if (has_scalar) {
    for (size_t i = 0; i < n; ++i, ++q) {
      cloud.scalars.push_back(*q == 0 ? std::numeric_limits<float>::quiet_NaN() : (*q - 1) / 254.0f);
    }
  }
  cloud.input_points = meta.value("input_points", n);
  cloud.voxel_size = meta.value("voxel_size", 0.0);
  return cloud;
}

std::string Base64Encode(const uint8_t* data, size_t size) {
  static const char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < size; i += 3) {
    const uint32_t v = (data[i] << 16) | (data[i + 1] << 8) | data[i + 2];
    out += kAlphabet[v >> 18];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  if (i < size) {
    const uint32_t v = (data[i] << 16) | (i + 1 < size ? data[i + 1] << 8 : 0);
    out += kAlphabet[v >> 18];
    out += kAlphabet[(v >> 12) & 63];
    out += i + 1 < size ? kAlphabet[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

std::vector<uint8_t> Base64Decode(const std::string& text) {
  THROW_CHECK(text.size() % 4 == 0) << "base64 length " << text.size() << " is not a multiple of 4";
  const auto value = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    return -1;
  };
  std::vector<uint8_t> out;
  out.reserve(text.size() / 4 * 3);
  for (size_t i = 0; i < text.size(); i += 4) {
    int v[4];
    int pad = 0;
    for (int k = 0; k < 4; ++k) {
      if (text[i + k] == '=' && i + 4 == text.size() && k >= 2) {
        v[k] = 0;
        ++pad;
      } else {
        THROW_CHECK(pad == 0 && (v[k] = value(text[i + k])) >= 0) << "bad base64 character at " << i + k;
      }
    }
    const uint32_t w = (v[0] << 18) | (v[1] << 12) | (v[2] << 6) | v[3];
    out.push_back(static_cast<uint8_t>(w >> 16));
    if (pad < 2) out.push_back(static_cast<uint8_t>((w >> 8) & 0xff));
    if (pad < 1) out.push_back(static_cast<uint8_t>(w & 0xff));
  }
  return out;
}

uint64_t WriteBlobScript(const std::string& path, const std::string& name, const std::vector<uint8_t>& bytes) {
  const std::string body = "(window.IGEV_BLOBS = window.IGEV_BLOBS || {})[" + nlohmann::json(name).dump() +
                           "] = \"" + Base64Encode(bytes.data(), bytes.size()) + "\";\n";
  WriteFileAtomically(path, [&](std::ostream& out) { out.write(body.data(), static_cast<std::streamsize>(body.size())); });
  return body.size();
}

}  // namespace igev::report
