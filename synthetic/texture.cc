#include "synthetic/texture.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>

#include <opencv2/imgproc.hpp>

#include "io/base/check.h"
#include "io/base/logging.h"
#include "io/image_io.h"

namespace igev::synthetic {
namespace {

bool IsPowerOfTwo(int v) { return v > 0 && (v & (v - 1)) == 0; }

int WrapRepeat(int i, int n) {
  const int m = i % n;
  return m < 0 ? m + n : m;
}

int WrapMirror(int i, int n) {
  const int m = WrapRepeat(i, 2 * n);
  return m < n ? m : 2 * n - 1 - m;
}

float Fade(float t) { return t * t * t * (t * (t * 6 - 15) + 10); }

// Periodic value noise: a p x p lattice of random values, smoothly interpolated; period p cells.
class LatticeNoise {
 public:
  LatticeNoise(int period, Rng& rng) : p_(period), values_(period * period) {
    for (float& v : values_) v = static_cast<float>(rng.Uniform());
  }
  // x, y in lattice cells.
  float operator()(float x, float y) const {
    const int x0 = static_cast<int>(std::floor(x));
    const int y0 = static_cast<int>(std::floor(y));
    const float fx = Fade(x - x0);
    const float fy = Fade(y - y0);
    const int xa = WrapRepeat(x0, p_), xb = WrapRepeat(x0 + 1, p_);
    const int ya = WrapRepeat(y0, p_), yb = WrapRepeat(y0 + 1, p_);
    const float top = values_[ya * p_ + xa] * (1 - fx) + values_[ya * p_ + xb] * fx;
    const float bottom = values_[yb * p_ + xa] * (1 - fx) + values_[yb * p_ + xb] * fx;
    return top * (1 - fy) + bottom * fy;
  }

 private:
  int p_;
  std::vector<float> values_;
};

enum class NoiseStyle { kFbm = 0, kTurbulence = 1, kRidged = 2 };

// Sum of octaves of periodic value noise, normalised to [0, 1]. CV_32FC1.
cv::Mat FractalNoise(int size, Rng& rng, int base_period, int octaves, double persistence, NoiseStyle style) {
  cv::Mat field(size, size, CV_32F, cv::Scalar(0));
  double amplitude = 1;
  for (int o = 0; o < octaves; ++o) {
    const int period = std::min(base_period << o, size / 2);
    const LatticeNoise noise(period, rng);
    const float scale = static_cast<float>(period) / size;
    for (int y = 0; y < size; ++y) {
      float* row = field.ptr<float>(y);
      for (int x = 0; x < size; ++x) {
        float n = noise(x * scale, y * scale);
        if (style == NoiseStyle::kTurbulence) n = std::abs(2 * n - 1);
        if (style == NoiseStyle::kRidged) n = (1 - std::abs(2 * n - 1)) * (1 - std::abs(2 * n - 1));
        row[x] += static_cast<float>(amplitude) * n;
      }
    }
    amplitude *= persistence;
  }
  cv::normalize(field, field, 0, 1, cv::NORM_MINMAX);
  return field;
}

cv::Mat RandomNoise(int size, Rng& rng) {
  const int base = 1 << rng.UniformInt(1, 4);
  const int octaves = rng.UniformInt(3, 7);
  const double persistence = rng.Uniform(0.4, 0.7);
  const auto style = static_cast<NoiseStyle>(rng.UniformInt(0, 2));
  return FractalNoise(size, rng, base, octaves, persistence, style);
}

Eigen::Vector3f HsvToRgb(float h, float s, float v) {
  const float c = v * s;
  const float hp = h * 6;
  const float x = c * (1 - std::abs(std::fmod(hp, 2.0f) - 1));
  Eigen::Vector3f rgb;
  switch (static_cast<int>(hp) % 6) {
    case 0: rgb = {c, x, 0}; break;
    case 1: rgb = {x, c, 0}; break;
    case 2: rgb = {0, c, x}; break;
    case 3: rgb = {0, x, c}; break;
    case 4: rgb = {x, 0, c}; break;
    default: rgb = {c, 0, x}; break;
  }
  return rgb + Eigen::Vector3f::Constant(v - c);
}

Eigen::Vector3f RandomColor(Rng& rng) {
  const float h = static_cast<float>(rng.Uniform());
  const float s = static_cast<float>(rng.Uniform(0.1, 1.0));
  const float v = static_cast<float>(rng.Uniform(0.12, 1.0));
  return HsvToRgb(h, s, v);
}

// Piecewise-linear colour ramp with 2-5 random stops (sRGB values in [0, 1]).
class ColorRamp {
 public:
  explicit ColorRamp(Rng& rng) {
    const int n = rng.UniformInt(2, 5);
    for (int i = 0; i < n; ++i) colors_.push_back(RandomColor(rng));
    // Contrast: keep the first and last stop apart in brightness so the ramp is not flat.
    if (std::abs(colors_.front().mean() - colors_.back().mean()) < 0.25f) {
      colors_.back() = Eigen::Vector3f::Ones() - colors_.front();
    }
  }
  Eigen::Vector3f operator()(float t) const {
    t = std::clamp(t, 0.0f, 1.0f) * (colors_.size() - 1);
    const int i = std::min(static_cast<int>(t), static_cast<int>(colors_.size()) - 2);
    const float f = t - i;
    return colors_[i] * (1 - f) + colors_[i + 1] * f;
  }

 private:
  std::vector<Eigen::Vector3f> colors_;
};

cv::Mat ApplyRamp(const cv::Mat& scalar, const ColorRamp& ramp) {
  cv::Mat out(scalar.size(), CV_32FC3);
  for (int y = 0; y < scalar.rows; ++y) {
    for (int x = 0; x < scalar.cols; ++x) {
      const Eigen::Vector3f c = ramp(scalar.at<float>(y, x));
      out.at<cv::Vec3f>(y, x) = cv::Vec3f(c.x(), c.y(), c.z());
    }
  }
  return out;
}

cv::Mat NoiseTexture(int size, Rng& rng) { return ApplyRamp(RandomNoise(size, rng), ColorRamp(rng)); }

cv::Mat CheckerTexture(int size, Rng& rng) {
  const int checks = 1 << rng.UniformInt(1, 4);
  const int cell = size / checks;
  const Eigen::Vector3f a = RandomColor(rng), b = RandomColor(rng);
  const cv::Mat modulation = RandomNoise(size, rng);
  const float strength = static_cast<float>(rng.Uniform(0.2, 0.8));
  cv::Mat out(size, size, CV_32FC3);
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      const Eigen::Vector3f c = (((x / cell) + (y / cell)) % 2 == 0 ? a : b) *
                                (1 - strength + strength * 2 * modulation.at<float>(y, x));
      out.at<cv::Vec3f>(y, x) = cv::Vec3f(c.x(), c.y(), c.z());
    }
  }
  return out;
}

cv::Mat StripeTexture(int size, Rng& rng) {
  const int families = rng.UniformInt(1, 2);
  cv::Mat t(size, size, CV_32F, cv::Scalar(families == 1 ? 0.0 : 1.0));
  for (int f = 0; f < families; ++f) {
    int kx = 0, ky = 0;
    while (kx == 0 && ky == 0) {
      kx = rng.UniformInt(-12, 12);
      ky = rng.UniformInt(0, 12);
    }
    const double phase = rng.Uniform(0, 2 * M_PI);
    const double sharpness = rng.LogUniform(1, 20);
    for (int y = 0; y < size; ++y) {
      for (int x = 0; x < size; ++x) {
        const double s = std::sin(2 * M_PI * (kx * x + ky * y) / size + phase);
        const float v = static_cast<float>(0.5 + 0.5 * std::tanh(sharpness * s) / std::tanh(sharpness));
        float& dst = t.at<float>(y, x);
        dst = families == 1 ? v : dst * v;
      }
    }
  }
  const cv::Mat noise = RandomNoise(size, rng);
  cv::Mat mixed = 0.8 * t + 0.2 * noise;
  return ApplyRamp(mixed, ColorRamp(rng));
}

cv::Mat VoronoiTexture(int size, Rng& rng) {
  const int n = rng.UniformInt(8, 90);
  std::vector<Eigen::Vector2f> sites(n);
  std::vector<Eigen::Vector3f> colors(n);
  for (int i = 0; i < n; ++i) {
    sites[i] = Eigen::Vector2f(rng.Uniform(0, size), rng.Uniform(0, size));
    colors[i] = RandomColor(rng);
  }
  const bool borders = rng.Bernoulli(0.6);
  const float border_width = static_cast<float>(rng.Uniform(1.0, 0.02 * size));
  const float half = 0.5f * size;
  cv::Mat out(size, size, CV_32FC3);
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      float d1 = 1e30f, d2 = 1e30f;
      int best = 0;
      for (int i = 0; i < n; ++i) {
        float dx = std::abs(x + 0.5f - sites[i].x());
        float dy = std::abs(y + 0.5f - sites[i].y());
        if (dx > half) dx = size - dx;  // torus distance keeps the texture tileable
        if (dy > half) dy = size - dy;
        const float d = std::sqrt(dx * dx + dy * dy);
        if (d < d1) {
          d2 = d1;
          d1 = d;
          best = i;
        } else if (d < d2) {
          d2 = d;
        }
      }
      Eigen::Vector3f c = colors[best];
      if (borders) c *= std::clamp(0.5f * (d2 - d1) / border_width, 0.15f, 1.0f);
      out.at<cv::Vec3f>(y, x) = cv::Vec3f(c.x(), c.y(), c.z());
    }
  }
  return out;
}

cv::Mat BlobTexture(int size, Rng& rng) {
  cv::Mat out = NoiseTexture(size, rng);
  const int shapes = rng.UniformInt(20, 140);
  for (int s = 0; s < shapes; ++s) {
    const Eigen::Vector3f c = RandomColor(rng);
    const cv::Scalar color(c.x(), c.y(), c.z());
    const double cx = rng.Uniform(0, size), cy = rng.Uniform(0, size);
    const double radius = rng.LogUniform(0.01, 0.15) * size;
    const int type = rng.UniformInt(0, 2);
    std::vector<cv::Point> polygon;
    const double a = rng.Uniform(0.3, 1.0) * radius;
    const double angle = rng.Uniform(0, 180);
    if (type == 2) {
      const int corners = rng.UniformInt(3, 7);
      for (int k = 0; k < corners; ++k) {
        const double phi = 2 * M_PI * (k + rng.Uniform(-0.3, 0.3)) / corners;
        const double r = radius * rng.Uniform(0.4, 1.0);
        polygon.emplace_back(static_cast<int>(std::lround(r * std::cos(phi))),
                             static_cast<int>(std::lround(r * std::sin(phi))));
      }
    }
    // Drawn at the 9 periodic offsets so shapes crossing the border continue on the other side.
    for (int oy = -1; oy <= 1; ++oy) {
      for (int ox = -1; ox <= 1; ++ox) {
        const cv::Point centre(static_cast<int>(std::lround(cx + ox * size)),
                               static_cast<int>(std::lround(cy + oy * size)));
        if (type == 0) {
          cv::circle(out, centre, static_cast<int>(radius), color, cv::FILLED, cv::LINE_AA);
        } else if (type == 1) {
          cv::ellipse(out, centre, cv::Size(static_cast<int>(radius), static_cast<int>(a)), angle, 0, 360, color,
                      cv::FILLED, cv::LINE_AA);
        } else {
          std::vector<cv::Point> shifted = polygon;
          for (cv::Point& p : shifted) p += centre;
          cv::fillPoly(out, std::vector<std::vector<cv::Point>>{shifted}, color, cv::LINE_AA);
        }
      }
    }
  }
  return out;
}

cv::Mat MarbleTexture(int size, Rng& rng) {
  const cv::Mat turbulence = FractalNoise(size, rng, 2, 6, 0.55, NoiseStyle::kTurbulence);
  const int kx = rng.UniformInt(1, 6), ky = rng.UniformInt(0, 6);
  const double warp = rng.Uniform(2, 10);
  cv::Mat t(size, size, CV_32F);
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      const double phase = 2 * M_PI * (kx * x + ky * y) / size + warp * turbulence.at<float>(y, x);
      t.at<float>(y, x) = static_cast<float>(0.5 + 0.5 * std::sin(phase));
    }
  }
  return ApplyRamp(t, ColorRamp(rng));
}

cv::Mat GenerateFloat(ProceduralKind kind, int size, Rng& rng) {
  switch (kind) {
    case ProceduralKind::kNoise: return NoiseTexture(size, rng);
    case ProceduralKind::kCheckerboard: return CheckerTexture(size, rng);
    case ProceduralKind::kStripes: return StripeTexture(size, rng);
    case ProceduralKind::kVoronoi: return VoronoiTexture(size, rng);
    case ProceduralKind::kBlobs: return BlobTexture(size, rng);
    case ProceduralKind::kMarble: return MarbleTexture(size, rng);
    case ProceduralKind::kMixed: {
      const auto a = static_cast<ProceduralKind>(rng.UniformInt(0, kNumProceduralKinds - 2));
      const auto b = static_cast<ProceduralKind>(rng.UniformInt(0, kNumProceduralKinds - 2));
      const cv::Mat ta = GenerateFloat(a, size, rng);
      const cv::Mat tb = GenerateFloat(b, size, rng);
      cv::Mat mask = FractalNoise(size, rng, 2, 4, 0.5, NoiseStyle::kFbm);
      const double sharp = rng.Uniform(4, 30);
      cv::Mat out(size, size, CV_32FC3);
      for (int y = 0; y < size; ++y) {
        for (int x = 0; x < size; ++x) {
          const float m = static_cast<float>(0.5 + 0.5 * std::tanh(sharp * (mask.at<float>(y, x) - 0.5)));
          out.at<cv::Vec3f>(y, x) = ta.at<cv::Vec3f>(y, x) * (1 - m) + tb.at<cv::Vec3f>(y, x) * m;
        }
      }
      return out;
    }
  }
  THROW_CHECK(false) << "unknown procedural kind";
  return {};
}

}  // namespace

Texture::Texture(const cv::Mat& rgb8, bool mirror_wrap, std::string name)
    : mirror_wrap_(mirror_wrap), name_(std::move(name)) {
  THROW_CHECK_EQ(rgb8.type(), CV_8UC3);
  THROW_CHECK(IsPowerOfTwo(rgb8.cols) && IsPowerOfTwo(rgb8.rows)) << rgb8.cols << "x" << rgb8.rows;
  std::array<float, 256> to_linear;
  for (int i = 0; i < 256; ++i) to_linear[i] = std::pow(i / 255.0f, 2.2f);
  cv::Mat level0(rgb8.size(), CV_32FC3);
  for (int y = 0; y < rgb8.rows; ++y) {
    for (int x = 0; x < rgb8.cols; ++x) {
      const cv::Vec3b& p = rgb8.at<cv::Vec3b>(y, x);
      level0.at<cv::Vec3f>(y, x) = cv::Vec3f(to_linear[p[0]], to_linear[p[1]], to_linear[p[2]]);
    }
  }
  levels_.push_back(level0);
  // Power-of-two sides make INTER_AREA an exact 2x2 box filter, which is wrap-independent.
  while (levels_.back().cols > 4 && levels_.back().rows > 4) {
    cv::Mat next;
    cv::resize(levels_.back(), next, cv::Size(levels_.back().cols / 2, levels_.back().rows / 2), 0, 0,
               cv::INTER_AREA);
    levels_.push_back(next);
  }
}

Eigen::Vector3f Texture::SampleLevel(float u, float v, int level) const {
  const cv::Mat& img = levels_[level];
  const float x = u * img.cols / levels_[0].cols - 0.5f;
  const float y = v * img.rows / levels_[0].rows - 0.5f;
  const int x0 = static_cast<int>(std::floor(x));
  const int y0 = static_cast<int>(std::floor(y));
  const float fx = x - x0, fy = y - y0;
  auto wrap = [this](int i, int n) { return mirror_wrap_ ? WrapMirror(i, n) : WrapRepeat(i, n); };
  const int xa = wrap(x0, img.cols), xb = wrap(x0 + 1, img.cols);
  const int ya = wrap(y0, img.rows), yb = wrap(y0 + 1, img.rows);
  const cv::Vec3f c = (img.at<cv::Vec3f>(ya, xa) * (1 - fx) + img.at<cv::Vec3f>(ya, xb) * fx) * (1 - fy) +
                      (img.at<cv::Vec3f>(yb, xa) * (1 - fx) + img.at<cv::Vec3f>(yb, xb) * fx) * fy;
  return Eigen::Vector3f(c[0], c[1], c[2]);
}

Eigen::Vector3f Texture::Sample(float u, float v, float lod) const {
  lod = std::clamp(lod, 0.0f, static_cast<float>(levels_.size() - 1));
  const int l0 = static_cast<int>(lod);
  const float f = lod - l0;
  const Eigen::Vector3f a = SampleLevel(u, v, l0);
  if (f <= 0 || l0 + 1 >= num_levels()) return a;
  return a * (1 - f) + SampleLevel(u, v, l0 + 1) * f;
}

cv::Mat GenerateProceduralTexture(ProceduralKind kind, int size, Rng& rng) {
  THROW_CHECK(IsPowerOfTwo(size) && size >= 16) << "texture size " << size;
  const cv::Mat texture = GenerateFloat(kind, size, rng);
  cv::Mat rgb8;
  texture.convertTo(rgb8, CV_8UC3, 255.0);  // saturating
  return rgb8;
}

bool TextureBankOptions::Check() const {
  return photo_probability >= 0 && photo_probability <= 1 && IsPowerOfTwo(size) && size >= 16 &&
         size <= 4096 && max_cached_photos >= 1;
}

std::vector<std::string> ListImageFiles(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  // (DataError is thrown directly: THROW_DATA_ERROR does not compile with the current check.h.)
  if (!fs::is_directory(dir, ec)) throw DataError(dir, "texture folder does not exist or is not a folder");
  static const std::vector<std::string> kExtensions = {".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp"};
  std::vector<std::string> files;
  for (fs::recursive_directory_iterator it(dir, fs::directory_options::follow_directory_symlink, ec), end;
       it != end && !ec; it.increment(ec)) {
    if (!it->is_regular_file(ec)) continue;
    std::string ext = it->path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    if (std::find(kExtensions.begin(), kExtensions.end(), ext) != kExtensions.end()) {
      files.push_back(it->path().string());
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}

TextureBank::TextureBank(const TextureBankOptions& options) : options_(options) {
  THROW_CHECK(options_.Check()) << "invalid TextureBankOptions";
  if (!options_.texture_dir.empty()) {
    photo_paths_ = ListImageFiles(options_.texture_dir);
    if (photo_paths_.empty()) {
      LOG_WARNING << "No image files under " << options_.texture_dir << "; using procedural textures only";
    }
    photo_failed_.assign(photo_paths_.size(), false);
  }
}

std::shared_ptr<const Texture> TextureBank::Draw(Rng& rng) {
  // The coin is always tossed so that the number stream does not depend on the folder's content.
  const bool photo = rng.Bernoulli(options_.photo_probability);
  if (photo && !photo_paths_.empty()) {
    if (auto texture = DrawPhoto(rng)) return texture;
  }
  return DrawProcedural(rng);
}

std::shared_ptr<const Texture> TextureBank::DrawProcedural(Rng& rng) {
  const auto kind = static_cast<ProceduralKind>(rng.UniformInt(0, kNumProceduralKinds - 1));
  return std::make_shared<Texture>(GenerateProceduralTexture(kind, options_.size, rng), false,
                                   "procedural" + std::to_string(static_cast<int>(kind)));
}

std::shared_ptr<const Texture> TextureBank::DrawPatchwork(int patches_per_side, Rng& rng) {
  const int size = options_.size;
  THROW_CHECK(patches_per_side >= 1 && IsPowerOfTwo(patches_per_side * size)) << "patchwork of " << patches_per_side;
  // Not the periodic kinds (checkers, stripes): the patchwork is there to have no repeats.
  static const ProceduralKind kKinds[] = {ProceduralKind::kNoise, ProceduralKind::kVoronoi, ProceduralKind::kBlobs,
                                          ProceduralKind::kMarble};
  cv::Mat patchwork(patches_per_side * size, patches_per_side * size, CV_8UC3);
  for (int row = 0; row < patches_per_side; ++row) {
    for (int col = 0; col < patches_per_side; ++col) {
      const ProceduralKind kind = kKinds[rng.UniformInt(0, 3)];
      GenerateProceduralTexture(kind, size, rng).copyTo(patchwork(cv::Rect(col * size, row * size, size, size)));
    }
  }
  return std::make_shared<Texture>(patchwork, false, "patchwork" + std::to_string(patches_per_side));
}

const cv::Mat* TextureBank::LoadPhoto(size_t index) {
  auto it = photo_cache_.find(index);
  if (it != photo_cache_.end()) return &it->second;
  if (photo_failed_[index]) return nullptr;
  cv::Mat image;
  try {
    image = io::ReadImageRgb(photo_paths_[index]);
  } catch (const Error& e) {
    LOG_WARNING << "Skipping texture " << photo_paths_[index] << ": " << e.what();
    photo_failed_[index] = true;
    return nullptr;
  }
  if (image.cols < 16 || image.rows < 16) {
    LOG_WARNING << "Skipping texture " << photo_paths_[index] << ": smaller than 16 px";
    photo_failed_[index] = true;
    return nullptr;
  }
  const int shorter = std::min(image.cols, image.rows);
  if (shorter > 1024) {
    const double s = 1024.0 / shorter;
    cv::resize(image, image, cv::Size(), s, s, cv::INTER_AREA);
  }
  if (static_cast<int>(photo_cache_.size()) >= options_.max_cached_photos) {
    photo_cache_.erase(cache_order_.front());
    cache_order_.erase(cache_order_.begin());
  }
  cache_order_.push_back(index);
  return &(photo_cache_[index] = image);
}

std::shared_ptr<const Texture> TextureBank::DrawPhoto(Rng& rng) {
  if (photo_paths_.empty()) return nullptr;
  const size_t index = static_cast<size_t>(rng.UniformInt(0, static_cast<int>(photo_paths_.size()) - 1));
  const double crop_fraction = rng.Uniform(0.25, 1.0);
  const double fx = rng.Uniform(), fy = rng.Uniform();
  const int rotation = rng.UniformInt(0, 3);
  const cv::Mat* image = LoadPhoto(index);
  if (image == nullptr) return nullptr;
  const int side = std::max(16, static_cast<int>(std::min(image->cols, image->rows) * crop_fraction));
  const int x0 = static_cast<int>(fx * (image->cols - side));
  const int y0 = static_cast<int>(fy * (image->rows - side));
  cv::Mat crop;
  cv::resize((*image)(cv::Rect(x0, y0, side, side)), crop, cv::Size(options_.size, options_.size), 0, 0,
             side > options_.size ? cv::INTER_AREA : cv::INTER_LINEAR);
  if (rotation > 0) cv::rotate(crop, crop, rotation - 1);  // ROTATE_90_CLOCKWISE=0, 180=1, 90CCW=2
  return std::make_shared<Texture>(crop, true, photo_paths_[index]);
}

}  // namespace igev::synthetic
