# FindGTest shim for scripts/lib/gpu_project: GoogleTest compiled from source there (GTest::gtest)
# satisfies find_package(GTest); without that target, CMake's own FindGTest runs.
if(TARGET GTest::gtest)
  set(GTest_FOUND TRUE)
  set(GTEST_FOUND TRUE)
else()
  list(REMOVE_ITEM CMAKE_MODULE_PATH "${CMAKE_CURRENT_LIST_DIR}")
  include("${CMAKE_ROOT}/Modules/FindGTest.cmake")
endif()
