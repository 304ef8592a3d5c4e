# Hostile-input tests.
#  * fuzz/regression_test (always, any compiler): replays every kept input under
#    tests/fuzz/regressions/<target>/ and every seed under tests/fuzz/corpus/<target>/ through the same
#    reader entry points as the fuzzers (tests/fuzz/fuzz_targets.cc); each must parse or throw DataError.
#  * With -DFUZZING_ENABLED=ON (clang only; scripts/fuzz.sh configures build-fuzz/ this way): one
#    libFuzzer binary per reader, fuzz_<target>, and the aggregate target `fuzz_targets`. The script
#    passes -fsanitize=fuzzer-no-link,address,undefined in CMAKE_CXX_FLAGS so the readers themselves
#    are instrumented; each binary links -fsanitize=fuzzer.
set(IGEV_FUZZ_TARGET_NAMES
  colmap_cameras_bin colmap_cameras_txt colmap_images_bin colmap_images_txt
  colmap_points3d_bin colmap_points3d_txt ply_cloud ply_mesh pfm colmap_array
  mvsnet_cam mvsnet_pair checkpoint checkpoint_zip checkpoint_pickle mat
  middlebury_calib middlebury_par strecha_camera)

if(NOT FUZZING_ENABLED)
  if(TARGET igev_eval AND TARGET igev_align)
    igev_add_test(NAME fuzz_regression_test CTEST_NAME fuzz/regression_test
      SRCS ../fuzz_regression_test.cc fuzz_targets.h fuzz_targets.cc
      LINK_LIBS igev_io igev_checkpoint igev_eval igev_align)
  endif()
  return()
endif()

if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "FUZZING_ENABLED needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++ "
                      "(scripts/fuzz.sh does)")
endif()
if(NOT CMAKE_CXX_FLAGS MATCHES "fuzzer-no-link")
  message(WARNING "FUZZING_ENABLED without -fsanitize=fuzzer-no-link in CMAKE_CXX_FLAGS: the readers are not "
                  "coverage-instrumented; use scripts/fuzz.sh")
endif()

# Only the reader sources of igev_eval / igev_align (the stereo layouts are in igev_io), so the fuzz
# build does not compile the evaluation, Ceres alignment and Open3D ICP code (CI builds this from
# scratch on 2 cores).
add_library(igev_fuzz_readers STATIC
  fuzz_targets.h fuzz_targets.cc
  ${PROJECT_SOURCE_DIR}/eval/mat_reader.cc
  ${PROJECT_SOURCE_DIR}/eval/alignment/reference_cameras.cc)
target_include_directories(igev_fuzz_readers PUBLIC ${PROJECT_SOURCE_DIR} PRIVATE ${MATIO_INCLUDE_DIR})
target_link_libraries(igev_fuzz_readers PUBLIC igev_io igev_checkpoint igev_base ${MATIO_LIBRARY})

add_custom_target(fuzz_targets)
foreach(name ${IGEV_FUZZ_TARGET_NAMES})
  add_executable(fuzz_${name} fuzz_main.cc)
  target_compile_definitions(fuzz_${name} PRIVATE IGEV_FUZZ_TARGET="${name}")
  target_link_libraries(fuzz_${name} PRIVATE igev_fuzz_readers)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(fuzz_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  add_dependencies(fuzz_targets fuzz_${name})
  # Replays the seeds and the kept crashes once (no mutation): ctest in build-fuzz/.
  set(dirs "")
  foreach(sub corpus regressions)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/${name})
      list(APPEND dirs ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/${name})
    endif()
  endforeach()
  if(dirs)
    add_test(NAME fuzz/${name}_replay COMMAND fuzz_${name} -runs=0 ${dirs})
  endif()
endforeach()
