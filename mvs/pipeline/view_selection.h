// Source-view selection and per-view depth ranges from a COLMAP sparse model.
//
// View selection is MVSNet's colmap2mvsnet.py score: for images i and j,
//   score(i, j) = sum over sparse points p seen by both of exp(-(theta - theta0)^2 / (2 sigma^2)),
// theta = angle (degrees) at p between the rays to the two camera centres, sigma = sigma1 if
// theta <= theta0 else sigma2 (defaults theta0 5, sigma1 1, sigma2 10: verified MVSNet defaults).
// So pairs with ~5 degrees of parallax score highest; nearly identical viewpoints (theta ~ 0) decay fast
// (sigma1 = 1) and wide baselines slowly (sigma2 = 10).
//
// Depth range: the `low`/`high` percentiles of the depths (z in the camera frame) of the sparse
// points the image observes, widened by a relative margin: [p_low * (1 - near_margin),
// p_high * (1 + far_margin)]. MVSNet uses the 1st/99th percentile without margin; COLMAP stretches
// by x0.75 / x1.25. The margin matters for IGEV because its 64 inverse-depth samples only span the
// given range: surfaces outside it cannot be recovered.
#pragma once

#include <optional>
#include <utility>
#include <vector>

#include "io/colmap_model.h"
#include "io/mvsnet_io.h"

namespace igev::mvs {

struct ViewSelectionOptions {
  double theta0_deg = 5.0;  // colmap2mvsnet.py --theta0
  double sigma1 = 1.0;      // colmap2mvsnet.py --sigma1 (theta <= theta0)
  double sigma2 = 10.0;     // colmap2mvsnet.py --sigma2 (theta > theta0)
  int max_sources = 10;     // sources kept per reference (IGEV's fusion reads at most 10)
  double min_score = 0.0;   // sources scoring <= this are dropped (0 keeps every co-visible view)
  bool Check() const;
};

// Scores every pair of the given images and returns one ViewPair per image, in `image_ids` order,
// whose ids are INDICES into `image_ids` (the DTU/MVSNet convention of 0..N-1 view ids) and whose
// sources are sorted by decreasing score. Images without any co-visible image get no sources.
std::vector<io::ViewPair> SelectSourceViews(const io::SparseModel& model, const std::vector<io::image_t>& image_ids,
                                            const ViewSelectionOptions& options);

struct DepthRangeOptions {
  double low_percentile = 1.0;    // percent, MVSNet colmap2mvsnet.py
  double high_percentile = 99.0;  // percent
  double near_margin = 0.2;       // relative widening towards the camera
  double far_margin = 0.2;        // relative widening away from the camera
  int min_points = 8;             // fewer observed points with positive depth -> no range
  bool Check() const;
};

// Depth range of one image from the sparse points it observes; nullopt if it sees fewer than
// min_points points in front of it.
std::optional<std::pair<double, double>> ComputeDepthRange(const io::SparseModel& model, io::image_t image_id,
                                                           const DepthRangeOptions& options);

}  // namespace igev::mvs
