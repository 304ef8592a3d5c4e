// The inference settings both networks share (IGEVStereoOptions and IGEVMVSOptions derive from
// this): iterations, the CPU fast paths, bf16 and adaptive iterations. What each one does to its
// network's stages is documented at the network's options.
#pragma once

#include <string>

namespace igev::core {

struct InferenceOptions {
  // GRU iterations (the authors' evaluation: 32; training: 22).
  int iterations = 32;
  // Keep every iteration's upsampled prediction in test mode too (one upsampling each).
  bool keep_all_iterations = false;
  // 2-D convolutions in channels-last memory format (oneDNN's fast CPU path).
  bool channels_last = true;
  // Fused ConvGRU gates when autograd is off (core::ConvGRU::ForwardFused).
  bool fused_gru = true;
  // With fused_gru: the update block's 3×3 convolutions on oneDNN's Winograd kernel where it
  // applies (float32 CPU; core::WinogradConv3x3). Rounding differs by about 2e-6 relative.
  bool winograd = true;
  // Opt-in bfloat16 inference on CPU (LibTorch CPU autocast) for the GRU update block and the
  // convolutions that feed it; every output stays float32. Off: the float32 path, unchanged.
  bool bf16 = false;
  // Opt-in adaptive iterations: > 0 stops the GRU loop (for the whole map) after the first
  // iteration, at or after adaptive_min_iterations, whose mean |update| is below this threshold,
  // in the network's units (stereo: full-resolution pixels; MVS: depth samples). 0 = always
  // `iterations`.
  double adaptive_threshold = 0;
  // Iterations always run before the adaptive test may stop the loop (clamped to `iterations`).
  int adaptive_min_iterations = 4;

  // Throws igev::Error naming `owner`.field for a bad value.
  void CheckInference(const std::string& owner) const;
};

}  // namespace igev::core
