// Process-wide LibTorch settings the networks rely on.
#pragma once

#include <string>

namespace igev::core {

// Sets LibTorch's intra-op thread count (at::set_num_threads) and OpenBLAS's, when LibTorch's BLAS
// is OpenBLAS, so that results depend on the count and not on the cores. num_threads <= 0 means
// std::thread::hardware_concurrency(). Debian's LibTorch defaults to one thread, so every program
// that runs a network should call this once at start-up. Returns the count now in effect.
int SetNumThreads(int num_threads = 0);

// True when this LibTorch build has CUDA and a device is visible.
bool CudaAvailable();

// Validates a device name for the networks: "cpu", "cuda" or "cuda:N". Throws igev::Error for
// anything else, and for CUDA when CudaAvailable() is false. Returns the name unchanged.
std::string CheckDeviceName(const std::string& device);

}  // namespace igev::core
