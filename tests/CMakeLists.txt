add_library(igev_test_main STATIC test_main.cc testing.h testing.cc)
target_include_directories(igev_test_main PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(igev_test_main PUBLIC GTest::gtest)
