// The device the LibTorch parity tests run on, and the numerics they need there (header-only, so
// that igev_test_main and the torch-free tests stay free of LibTorch).
//
//   IGEV_TEST_DEVICE=cpu (default) | cuda | cuda:N
//
// On CPU nothing changes: the tests keep their CPU tolerances and paths. On CUDA (a CUDA LibTorch,
// scripts/gpu_check.sh, docs/gpu.md) PrepareTestDevice() turns TF32 off in cuBLAS and cuDNN and makes
// cuDNN deterministic with its autotuner off, and the tests use their CUDA tolerances (DeviceTol).
//
// Device references (the shipped models on the test device against the same on a CPU):
//   IGEV_DEVICE_REFERENCE_DIR=DIR      where <name>.pt reference files are read (and written)
//   IGEV_WRITE_DEVICE_REFERENCE=1      on CPU: the tests write their inputs and outputs there
// scripts/gpu_check.sh --prepare writes them here with Debian's LibTorch, and the GPU run compares
// the CUDA outputs with them (and with the CPU of the same process).
#pragma once

#include <ATen/Context.h>
#include <gtest/gtest.h>
#include <torch/cuda.h>
#include <torch/torch.h>

#include <cstdint>
#include <cstdlib>
#include <map>
#include <string>

#include "io/base/file_util.h"
#include "stereo/core/state_dict.h"

namespace igev::testing {

// $IGEV_TEST_DEVICE, or "cpu".
inline std::string TestDeviceName() {
  const char* env = std::getenv("IGEV_TEST_DEVICE");
  return env != nullptr && *env != '\0' ? std::string(env) : std::string("cpu");
}

// The test device. A malformed name throws (c10::Error), which fails the test that asked.
inline torch::Device TestDevice() { return torch::Device(TestDeviceName()); }

inline bool TestOnCpu() { return TestDevice().is_cpu(); }

// Readies the test device and returns "" or, when it cannot be used, why. For CUDA:
//  * TF32 off in cuBLAS and cuDNN. The fixtures are float32 numbers of the authors' code on a CPU.
//    With TF32 (LibTorch's default for cuDNN convolutions on Ampere and later) every convolution
//    rounds its inputs to 10 mantissa bits, about 5e-4 relative, and the 40-odd convolutions before
//    an output compound that far past any float32 tolerance; with TF32 off a CUDA convolution is a
//    float32 convolution that differs from the CPU's only in summation order.
//  * cuDNN deterministic, its autotuner (benchmark) off: the same algorithm on every run, so the
//    same input gives the same bits. The tests that compare two runs exactly (adaptive iterations,
//    the padding path) rely on it, and a failure can be rerun and gives the same numbers.
inline std::string PrepareTestDevice() {
  const std::string name = TestDeviceName();
  const torch::Device device(name);
  if (device.is_cpu()) return "";
  if (!device.is_cuda()) return "IGEV_TEST_DEVICE=" + name + ": only cpu, cuda and cuda:N are supported";
  if (!torch::cuda::is_available()) return "IGEV_TEST_DEVICE=" + name + " but this LibTorch has no usable CUDA device";
  const int64_t count = static_cast<int64_t>(torch::cuda::device_count());  // size_t in 1.13, DeviceIndex later
  if (device.has_index() && static_cast<int64_t>(device.index()) >= count) {
    return "IGEV_TEST_DEVICE=" + name + " but only " + std::to_string(count) + " CUDA devices";
  }
  at::Context& ctx = at::globalContext();
  ctx.setAllowTF32CuBLAS(false);
  ctx.setAllowTF32CuDNN(false);
  ctx.setDeterministicCuDNN(true);
  ctx.setBenchmarkCuDNN(false);
  return "";
}

// The tolerance for the test device: `cpu` on CPU, `cuda` on CUDA. Each call site states why its
// CUDA value is what it is.
inline double DeviceTol(double cpu, double cuda) { return TestOnCpu() ? cpu : cuda; }

// A tensor on the CPU (dtype kept), for comparisons with fixture tensors.
inline torch::Tensor Host(const torch::Tensor& t) { return t.defined() ? t.to(torch::kCPU) : t; }

// $IGEV_DEVICE_REFERENCE_DIR/<file>, or "" when the variable is unset.
inline std::string DeviceReferencePath(const std::string& file) {
  const char* dir = std::getenv("IGEV_DEVICE_REFERENCE_DIR");
  return dir != nullptr && *dir != '\0' ? JoinPath(dir, file) : std::string();
}

// IGEV_WRITE_DEVICE_REFERENCE=1.
inline bool WritingDeviceReference() {
  const char* env = std::getenv("IGEV_WRITE_DEVICE_REFERENCE");
  return env != nullptr && std::string(env) == "1";
}

// Named tensors to a file (the checkpoint writer's format: an OrderedDict, readable by torch.load)
// and back. Names must not contain '.'.
inline void SaveTensors(const std::string& path, const std::map<std::string, torch::Tensor>& tensors) {
  torch::nn::Module holder;
  for (const auto& [name, t] : tensors) holder.register_buffer(name, t.detach().to(torch::kCPU).contiguous());
  const size_t slash = path.find_last_of('/');
  if (slash != std::string::npos && slash > 0) CreateDirs(path.substr(0, slash));
  core::SaveCheckpoint(path, holder, /*prefix=*/"", /*wrap_key=*/"");
}

inline std::map<std::string, torch::Tensor> LoadTensors(const std::string& path) {
  std::map<std::string, torch::Tensor> out;
  for (const auto& [name, t] : core::LoadCheckpoint(path, "")) out[name] = t;
  return out;
}

}  // namespace igev::testing

// Readies the test device (PrepareTestDevice) or fails the test with the reason: a test run that
// names CUDA must not pass by skipping.
#define IGEV_PREPARE_TEST_DEVICE()                                                  \
  do {                                                                             \
    const std::string igev_device_problem = ::igev::testing::PrepareTestDevice();  \
    if (!igev_device_problem.empty()) FAIL() << igev_device_problem;               \
  } while (0)
