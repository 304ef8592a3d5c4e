add_library(igev_test_main STATIC test_main.cc testing.h testing.cc)
target_include_directories(igev_test_main PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(igev_test_main PUBLIC GTest::gtest igev_base)
# Hostile input and interruptions: fuzz regression replay, resume test and the MPI test; the libFuzzer targets
# themselves only with -DFUZZING_ENABLED=ON (clang, scripts/fuzz.sh).
add_subdirectory(fuzz)
add_subdirectory(resume)
add_subdirectory(cluster)
