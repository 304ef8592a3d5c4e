#include "stereo/core/forward_util.h"

#include <torch/cuda.h>

namespace igev::core {

StageClock::StageClock(bool enabled, const torch::Device& device) : enabled_(enabled), cuda_(device.is_cuda()) {}

void StageClock::Lap(double* wall, double* cpu) {
  if (cuda_) torch::cuda::synchronize();
  *wall = stage_.WallSeconds();
  *cpu = stage_.CpuSeconds();
  stage_.Restart();
}

void StageClock::AddLap(double* wall, double* cpu) {
  if (!enabled_) return;
  double w = 0, c = 0;
  Lap(&w, &c);
  *wall += w;
  *cpu += c;
}

void StageClock::AppendLap(std::vector<double>* wall, std::vector<double>* cpu) {
  if (!enabled_) return;
  double w = 0, c = 0;
  Lap(&w, &c);
  wall->push_back(w);
  cpu->push_back(c);
}

}  // namespace igev::core
