// Shared GoogleTest main: fixed seed for the C RNG so tests are repeatable.
#include <gtest/gtest.h>

#include <cstdlib>

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  std::srand(42);
  return RUN_ALL_TESTS();
}
