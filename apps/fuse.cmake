# igev_fuse: depth-map fusion on a DTU-layout scan or an igev_mvs workspace.
igev_add_executable(NAME igev_fuse SRCS fuse.cc LINK_LIBS igev_fusion igev_app_common)
if(TARGET igev_mvs_scene)
  # torch-free scene loading, for --workspace (the same input as `igev_mvs fuse`).
  target_link_libraries(igev_fuse PRIVATE igev_mvs_scene)
  target_compile_definitions(igev_fuse PRIVATE IGEV_FUSE_WITH_MVS_SCENE)
endif()

if(TESTS_ENABLED)
  # Bad input: exit status exactly 1, a message naming the path, nothing written.
  add_test(NAME apps/fuse_bad_input_test
    COMMAND sh -c "out=$(\"$0\" --scan \"$1/no_such_scan\" --output-dir \"$1/fuse_bad_input_out\" 2>&1); \
rc=$?; echo \"$out\"; [ $rc -eq 1 ] && echo \"$out\" | grep -q no_such_scan && [ ! -e \"$1/fuse_bad_input_out\" ]"
            $<TARGET_FILE:igev_fuse> ${PROJECT_BINARY_DIR})
  # The authors' DTU layout fixture end to end (cloud + mesh); the count is the reference's.
  set(IGEV_FUSION_FIXTURE ${PROJECT_SOURCE_DIR}/../shared/fixtures/fusion_dtu_layout)
  add_test(NAME apps/fuse_fixture_test
    COMMAND igev_fuse --scan ${IGEV_FUSION_FIXTURE}/scan --depth-dir ${IGEV_FUSION_FIXTURE}/pred/depth_est
            --output-dir ${PROJECT_BINARY_DIR}/fuse_fixture_out --mesh --mesh-depth 7)
  set_tests_properties(apps/fuse_fixture_test PROPERTIES LABELS data
    PASS_REGULAR_EXPRESSION "fused cloud: 40928 points.*mesh: [1-9][0-9]* vertices")
endif()
