// Textures for the synthetic renderer: a mip-mapped albedo image, procedural generators and a bank
// that mixes procedural textures with photographs from a folder.
//
// Albedo is stored in linear RGB (sRGB-encoded inputs are decoded with gamma 2.2), CV_32FC3 in [0, 1].
// Texture coordinates are in level-0 texels; texel centres sit at half-integers (OpenGL convention).
// Procedural textures are tileable (periodic lattices, wrap-around distances), so they repeat without
// seams; photographs are sampled with mirrored repeat to hide their borders.
#pragma once

#include <Eigen/Core>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "synthetic/random.h"

namespace igev::synthetic {

class Texture {
 public:
  // `rgb8` is an 8-bit sRGB image (CV_8UC3, RGB order); its sides must be powers of two.
  Texture(const cv::Mat& rgb8, bool mirror_wrap, std::string name);

  // Trilinear lookup at (u, v) level-0 texels and level of detail `lod` (0 = full resolution,
  // 1 = half, ...; clamped to the pyramid). Returns linear albedo.
  Eigen::Vector3f Sample(float u, float v, float lod) const;
  // Bilinear lookup in one pyramid level.
  Eigen::Vector3f SampleLevel(float u, float v, int level) const;

  int size() const { return levels_[0].cols; }
  int num_levels() const { return static_cast<int>(levels_.size()); }
  const std::string& name() const { return name_; }
  const cv::Mat& level(int i) const { return levels_[i]; }

 private:
  std::vector<cv::Mat> levels_;  // CV_32FC3 linear albedo, level i is 2^-i of level 0
  bool mirror_wrap_;
  std::string name_;
};

enum class ProceduralKind {
  kNoise,         // multi-octave value noise (fBm / turbulence / ridged), colour-ramped
  kCheckerboard,  // two-colour checkers, noise-modulated
  kStripes,       // one or two families of periodic stripes, colour-ramped
  kVoronoi,       // cells with random colours, optional dark borders
  kBlobs,         // random ellipses and polygons over a noise background
  kMarble,        // sinusoid warped by turbulence, colour-ramped
  kMixed,         // two of the above blended through a noise mask
};
constexpr int kNumProceduralKinds = 7;

// A tileable 8-bit sRGB texture of size x size (size a power of two >= 16), deterministic in `rng`.
cv::Mat GenerateProceduralTexture(ProceduralKind kind, int size, Rng& rng);

struct TextureBankOptions {
  // Folder searched recursively for .jpg/.jpeg/.png/.bmp/.tif/.tiff/.webp photographs; "" = procedural
  // textures only. Files are taken in sorted path order, so a seed gives the same draws on every run.
  std::string texture_dir;
  // Probability that Draw() returns a photograph when the folder holds any (0..1).
  double photo_probability = 0.5;
  // Side of every texture in texels (a power of two, 16..4096). Photos are cropped square and resized.
  int size = 512;
  // Decoded photographs kept in memory (each downscaled to at most 1024 px on its shorter side).
  int max_cached_photos = 64;

  bool Check() const;
};

class TextureBank {
 public:
  explicit TextureBank(const TextureBankOptions& options);

  // A new random texture: a photo crop with probability photo_probability (if photos exist), else a
  // procedural one of a random kind.
  std::shared_ptr<const Texture> Draw(Rng& rng);
  std::shared_ptr<const Texture> DrawProcedural(Rng& rng);
  // patches_per_side^2 independent procedural textures (not checkers or stripes) side by side in one
  // texture (side patches_per_side * size, a power of two): a large surface without a repeat that
  // keeps the detail of a small texture (the demo scene's floor and walls).
  std::shared_ptr<const Texture> DrawPatchwork(int patches_per_side, Rng& rng);
  // nullptr if the bank has no (readable) photographs.
  std::shared_ptr<const Texture> DrawPhoto(Rng& rng);

  size_t num_photos() const { return photo_paths_.size(); }
  const TextureBankOptions& options() const { return options_; }

 private:
  const cv::Mat* LoadPhoto(size_t index);

  TextureBankOptions options_;
  std::vector<std::string> photo_paths_;
  std::vector<bool> photo_failed_;
  std::map<size_t, cv::Mat> photo_cache_;  // index -> decoded, downscaled RGB8
  std::vector<size_t> cache_order_;        // insertion order, for eviction
};

// Lists the image files under `dir` (recursively), sorted; throws DataError if `dir` is not a folder.
std::vector<std::string> ListImageFiles(const std::string& dir);

}  // namespace igev::synthetic
