// report_fixture_writer: writes the report fixture (report_fixture.h) into folders, for the command
// test (report_command_test.sh), for timing large pages and for looking at the pages by hand:
//   report_fixture_writer [--floor-points N] WORKSPACE ALIGNED [STEREO_DIR DTU_DIR MVS_DIR]
// --floor-points N: N x N floor points and ~3/4 N^2 on the ball (default 140: 34 300 fused points).
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

#include "report/report_fixture.h"

int main(int argc, char** argv) {
  igev::report::testing::FixtureOptions options;
  std::vector<std::string> folders;
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "--floor-points" && i + 1 < argc) {
      options.floor_points_per_axis = std::atoi(argv[++i]);
    } else {
      folders.push_back(argv[i]);
    }
  }
  if ((folders.size() != 2 && folders.size() != 5) || options.floor_points_per_axis < 2) {
    std::fprintf(stderr, "usage: %s [--floor-points N] WORKSPACE ALIGNED [STEREO_DIR DTU_DIR MVS_DIR]\n", argv[0]);
    return 2;
  }
  try {
    igev::report::testing::WriteFixtureWorkspace(folders[0], folders[1], options);
    if (folders.size() == 5) {
      igev::report::testing::WriteFixtureStereoEval(folders[2]);
      igev::report::testing::WriteFixtureDtuEval(folders[3]);
      igev::report::testing::WriteFixtureMvsEval(folders[4]);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "report_fixture_writer: %s\n", e.what());
    return 1;
  }
  return 0;
}
