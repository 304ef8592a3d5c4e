# igev_mesh: screened Poisson meshing of a point cloud with density trimming.
igev_add_executable(NAME igev_mesh SRCS mesh.cc LINK_LIBS igev_fusion igev_app_common)

if(TESTS_ENABLED)
  # Bad input: exit status exactly 1, a message naming the file, no mesh written.
  add_test(NAME apps/mesh_bad_input_test
    COMMAND sh -c "out=$(\"$0\" --input \"$1/no_such_cloud.ply\" --output \"$1/no_mesh.ply\" 2>&1); rc=$?; \
echo \"$out\"; [ $rc -eq 1 ] && echo \"$out\" | grep -q no_such_cloud.ply && [ ! -e \"$1/no_mesh.ply\" ]"
            $<TARGET_FILE:igev_mesh> ${PROJECT_BINARY_DIR})
endif()
