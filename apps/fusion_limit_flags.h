// The command-line flags of the fusion's real-scene limits (fusion::FusionLimits), shared by
// `igev_mvs fuse|run` and `igev_fuse`. The limits stay NaN unless given; fusion::SetFusionLimits then
// picks the real-scene defaults or the authors' values by the input.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "fusion/fusion.h"

namespace igev::apps {

// `real_input` and `dtu_input` name the inputs in the help, e.g. "--workspace" and "--scan".
inline void AddFusionLimitOptions(CLI::App* app, fusion::FusionLimits* limits, int* texture_window,
                                  const std::string& real_input, const std::string& dtu_input) {
  app->add_option("--min-log-scale", limits->min_log_scale,
                  "dynamic: lowest t of the threshold search, i.e. loosen at most 10^-t times the authors' base "
                  "tolerances (default -0.5 for " + real_input + ", the authors' -2 for " + dtu_input + ")");
  app->add_option("--min-confidence", limits->min_confidence,
                  "dynamic: also drop pixels of confidence <= this (default 0.9 for " + real_input + ", 0 = off for " +
                      dtu_input + ", as the authors')")
      ->check(CLI::Range(0.0, 0.999));
  app->add_option("--min-texture", limits->min_texture,
                  "drop pixels whose image is flat: grey-level deviation over --texture-window below this (default 1 "
                  "for " + real_input + ", 0 = off for " + dtu_input + ")")
      ->check(CLI::NonNegativeNumber);
  app->add_option("--texture-window", *texture_window, "side of the --min-texture window (odd, >= 3)")
      ->check(CLI::Range(3, 99));
}

}  // namespace igev::apps
