#include "stereo/core/runtime.h"

#include <dlfcn.h>
#include <torch/torch.h>

#include <thread>

#include "io/base/check.h"

namespace igev::core {

int SetNumThreads(int num_threads) {
  if (num_threads <= 0) num_threads = static_cast<int>(std::thread::hardware_concurrency());
  if (num_threads <= 0) num_threads = 1;
  at::set_num_threads(num_threads);
  // at::set_num_threads does not reach OpenBLAS, which Debian's LibTorch calls through libblas.so.3:
  // its pthread build sizes its own pool from the CPU affinity mask, so without this a 1-thread run
  // still multiplies matrices on every allowed core, and its rounding depends on how many cores
  // that is (a process pinned by mpirun differs from an unpinned one). Looked up at run time: other
  // BLAS builds (or a LibTorch with MKL) have no such symbol, and there is nothing to do.
  using SetBlasThreads = void (*)(int);
  if (const auto set_blas_threads = reinterpret_cast<SetBlasThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"))) {
    set_blas_threads(num_threads);
  }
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
