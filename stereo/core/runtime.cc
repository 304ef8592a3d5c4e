#include "stereo/core/runtime.h"

#include <torch/torch.h>

#include <thread>

#include "io/base/check.h"

namespace igev::core {

int SetNumThreads(int num_threads) {
  if (num_threads <= 0) num_threads = static_cast<int>(std::thread::hardware_concurrency());
  if (num_threads <= 0) num_threads = 1;
  at::set_num_threads(num_threads);
  return at::get_num_threads();
}

bool CudaAvailable() { return torch::cuda::is_available(); }

std::string CheckDeviceName(const std::string& device) {
  THROW_CHECK(device == "cpu" || device == "cuda" || device.rfind("cuda:", 0) == 0)
      << "unknown device '" << device << "' (expected cpu, cuda or cuda:N)";
  if (device != "cpu") {
    THROW_CHECK(CudaAvailable()) << "device '" << device << "' requested but this LibTorch has no usable CUDA";
  }
  return device;
}

}  // namespace igev::core
