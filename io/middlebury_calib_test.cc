#include "io/middlebury_calib.h"

#include <gtest/gtest.h>

#include <sstream>

#include "io/base/check.h"
#include "tests/testing.h"

namespace igev::io {
namespace {

std::string MessageOf(const std::string& text) {
  std::istringstream in(text);
  try {
    ReadMiddleburyCalib(in, "calib.txt");
  } catch (const DataError& e) {
    return e.what();
  }
  return "";
}

TEST(MiddleburyCalib, RealFiles) {
  IGEV_SHARED_OR_SKIP(art, "data/middlebury2014-Q/ArtL/calib.txt");
  const MiddleburyCalib m = ReadMiddleburyCalib(art);
  EXPECT_DOUBLE_EQ(m.cam0[0], 935);
  EXPECT_DOUBLE_EQ(m.cam0[2], 148);
  EXPECT_TRUE(m.has_cam1);
  EXPECT_DOUBLE_EQ(m.cam1[2], 198);
  EXPECT_DOUBLE_EQ(m.doffs, 50);  // = cx1 - cx0
  EXPECT_DOUBLE_EQ(m.baseline, 160);
  EXPECT_EQ(m.width, 347);
  EXPECT_EQ(m.height, 277);
  EXPECT_EQ(m.ndisp, 64);
  EXPECT_DOUBLE_EQ(m.vmax, 58);
  IGEV_SHARED_OR_SKIP(eth, "data/eth3d-two-view/playground/calib.txt");
  const MiddleburyCalib e = ReadMiddleburyCalib(eth);  // ETH3D: no isint/vmin/...
  EXPECT_DOUBLE_EQ(e.baseline, 59.5549);
  EXPECT_EQ(e.ndisp, 941);
  EXPECT_EQ(e.isint, 0);
}

TEST(MiddleburyCalib, MinimalFileCommentsAndCommas) {
  std::istringstream in("# hand-written\ncam0=[700, 0, 320; 0, 700, 240; 0, 0, 1]\n\nbaseline = 0.12\nfoo=bar\n");
  const MiddleburyCalib m = ReadMiddleburyCalib(in, "calib.txt");
  EXPECT_DOUBLE_EQ(m.cam0[4], 700);
  EXPECT_DOUBLE_EQ(m.baseline, 0.12);
  EXPECT_FALSE(m.has_cam1);
  EXPECT_EQ(m.width, 0);  // absent
  EXPECT_EQ(m.ndisp, 0);
}

TEST(MiddleburyCalib, BadInputNamesTheProblem) {
  const std::string k = "cam0=[1 0 0; 0 1 0; 0 0 1]\n";
  EXPECT_NE(MessageOf("baseline=1\n").find("'cam0'"), std::string::npos);
  EXPECT_NE(MessageOf(k).find("'baseline'"), std::string::npos);
  EXPECT_NE(MessageOf("cam0=[1 0 0; 0 1 0]\nbaseline=1\n").find("cam0 matrix"), std::string::npos);  // 6 values
  EXPECT_NE(MessageOf("cam0=1 0 0 0 1 0 0 0 1\nbaseline=1\n").find("cam0 matrix"), std::string::npos);  // no brackets
  EXPECT_NE(MessageOf(k + "baseline=-3\n").find("baseline must be > 0"), std::string::npos);
  EXPECT_NE(MessageOf(k + "baseline=nan\n").find("'baseline'"), std::string::npos);
  EXPECT_NE(MessageOf(k + "baseline=1\nwidth=12.5\n").find("'width'"), std::string::npos);
  EXPECT_NE(MessageOf(k + "baseline=1\nndisp=0\n").find("'ndisp'"), std::string::npos);
  EXPECT_NE(MessageOf("cam0=[0 0 0; 0 1 0; 0 0 1]\nbaseline=1\n").find("focal"), std::string::npos);
  EXPECT_NE(MessageOf("this is not a calib file\n").find("line 1"), std::string::npos);
  EXPECT_NE(MessageOf("baseline=1\n").find("calib.txt"), std::string::npos);  // names the source
  try {
    ReadMiddleburyCalib("/nonexistent/calib.txt");
    FAIL() << "no error for a missing file";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/calib.txt"), std::string::npos);
  }
}

}  // namespace
}  // namespace igev::io
