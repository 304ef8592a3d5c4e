// What the LibTorch parity tests share (header-only, with tests/test_device.h): the largest
// difference of two tensors, and ExpectClose, which compares a result with a fixture tensor and
// remembers the worst diff/tolerance ratio, which ParityTest prints after each test as its margin.
#pragma once

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <iostream>
#include <string>

#include "stereo/core/runtime.h"
#include "tests/test_device.h"

namespace igev::testing {

// max |a - b| in float64, on the host.
inline double MaxAbsDiff(const torch::Tensor& a, const torch::Tensor& b) {
  return (Host(a).to(torch::kFloat64) - Host(b).to(torch::kFloat64)).abs().max().item<double>();
}

// The worst diff/tolerance of ExpectClose since the last ResetParityMargin, and where it was.
struct ParityMargin {
  double worst_ratio = 0.0;
  std::string worst_name;
};
inline ParityMargin& CurrentParityMargin() {
  static ParityMargin margin;
  return margin;
}

// Compares `actual` with the fixture tensor `expected`: absolute tolerance `tol`, or with
// `relative` tol x max(1, max|expected|).
inline void ExpectClose(const std::string& name, const torch::Tensor& actual, const torch::Tensor& expected,
                        double tol, bool relative) {
  ASSERT_TRUE(actual.defined()) << name << " was not produced";
  ASSERT_EQ(actual.sizes(), expected.sizes()) << name;
  const double scale = relative ? std::max(1.0, expected.abs().max().item<double>()) : 1.0;
  const double diff = MaxAbsDiff(actual, expected);
  ParityMargin& margin = CurrentParityMargin();
  if (diff / (tol * scale) > margin.worst_ratio) {
    margin.worst_ratio = diff / (tol * scale);
    margin.worst_name = name;
  }
  EXPECT_LE(diff, tol * scale) << name << ": max |diff| " << diff << " (tolerance " << tol * scale << ")";
}

// Fixture of the parity tests: readies the test device and the threads, and reports the margin.
class ParityTest : public ::testing::Test {
 protected:
  void SetUp() override {
    IGEV_PREPARE_TEST_DEVICE();
    core::SetNumThreads();
    CurrentParityMargin() = ParityMargin();
  }
  void TearDown() override {
    const ParityMargin& margin = CurrentParityMargin();
    if (margin.worst_name.empty()) return;
    std::cerr << "worst diff/tolerance " << margin.worst_ratio << " at " << margin.worst_name << " on "
              << TestDeviceName() << "\n";
    RecordProperty("worst_ratio", std::to_string(margin.worst_ratio) + " " + margin.worst_name);
  }
};

}  // namespace igev::testing
