# igev_stereo: rectified pairs -> disparity PFM / 16-bit PNG / colour PNG, depth and point clouds.
if(TARGET igev_stereo_matcher)
  igev_add_executable(NAME igev_stereo SRCS stereo.cc
    LINK_LIBS igev_stereo_matcher igev_checkpoint igev_app_common)
  if(TESTS_ENABLED)
    # A scale outside [0.01, 4]: refused by the flag parser, naming the flag, before anything is written.
    add_test(NAME apps/stereo_bad_scale_test
      COMMAND sh -c "for s in 0 -1 4.5; do out=$(\"$0\" --left l.png --right r.png --out \"$1/stereo_bad_scale_out\" \
--scale $s 2>&1); rc=$?; echo \"$out\"; [ $rc -ne 0 ] && echo \"$out\" | grep -q -- --scale || exit 1; done; \
[ ! -e \"$1/stereo_bad_scale_out\" ]"
              $<TARGET_FILE:igev_stereo> ${PROJECT_BINARY_DIR})
  endif()
endif()
