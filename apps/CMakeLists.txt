# One executable per command; each command parses flags (CLI11) into an Options struct and calls one
# library entry point.
find_path(CLI11_INCLUDE_DIR CLI/CLI.hpp REQUIRED)
add_library(igev_app_common INTERFACE)
target_include_directories(igev_app_common INTERFACE ${CLI11_INCLUDE_DIR})

# Default-model lookup (data/models, or $IGEV_MODEL_DIR) and benchmark helpers shared by the apps.
igev_add_library(NAME igev_app_util SRCS app_util.h app_util.cc bench_util.h bench_util.cc PUBLIC_LINK_LIBS igev_base)
target_compile_definitions(igev_app_util PRIVATE IGEV_DEFAULT_MODEL_DIR="${PROJECT_SOURCE_DIR}/data/models")
target_link_libraries(igev_app_common INTERFACE igev_app_util)

# igev_eval_dtu: DTU point-cloud evaluation (eval/dtu_eval_run.h); igev_bench_dtu_eval: its speed and
# memory on a synthetic DTU-size scan (3 M STL + 10 M prediction points by default).
igev_add_executable(NAME igev_eval_dtu SRCS eval_dtu.cc LINK_LIBS igev_eval igev_report igev_app_common)
igev_add_executable(NAME igev_bench_dtu_eval SRCS bench_dtu_eval.cc
  LINK_LIBS igev_eval igev_app_common nlohmann_json::nlohmann_json)

# igev_eval_cloud: a point cloud against a ground-truth cloud (eval/cloud_eval.h): precision, recall and
# F-score at distance thresholds, accuracy and completeness.
igev_add_executable(NAME igev_eval_cloud SRCS eval_cloud.cc LINK_LIBS igev_eval igev_app_common)
# igev_eval_depth: depth maps against ground-truth depth maps (eval/depth_map_eval.h): relative error per view.
igev_add_executable(NAME igev_eval_depth SRCS eval_depth.cc LINK_LIBS igev_eval igev_app_common)

# igev_fuse: depth-map fusion on a DTU-layout scan or an igev_mvs workspace (igev_mvs_scene: the
# torch-free scene loading of `igev_mvs fuse`).
igev_add_executable(NAME igev_fuse SRCS fuse.cc LINK_LIBS igev_fusion igev_mvs_scene igev_app_common)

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

# igev_mesh: screened Poisson meshing of a point cloud with density trimming.
igev_add_executable(NAME igev_mesh SRCS mesh.cc LINK_LIBS igev_fusion igev_app_common)

if(TESTS_ENABLED)
  # Bad input: exit status exactly 1, a message naming the file, no mesh written.
  add_test(NAME apps/mesh_bad_input_test
    COMMAND sh -c "out=$(\"$0\" --input \"$1/no_such_cloud.ply\" --output \"$1/no_mesh.ply\" 2>&1); rc=$?; \
echo \"$out\"; [ $rc -eq 1 ] && echo \"$out\" | grep -q no_such_cloud.ply && [ ! -e \"$1/no_mesh.ply\" ]"
            $<TARGET_FILE:igev_mesh> ${PROJECT_BINARY_DIR})
endif()

igev_add_executable(NAME igev_mvs SRCS mvs.cc
  LINK_LIBS igev_mvs_pipeline igev_mvs_scene igev_fusion igev_checkpoint igev_report igev_app_common)

# igev_stereo: rectified pairs -> disparity PFM / 16-bit PNG / colour PNG, depth and point clouds.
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

# igev_align: align a COLMAP reconstruction (and its clouds/meshes) to benchmark reference cameras.
igev_add_executable(NAME igev_align_app SRCS align.cc LINK_LIBS igev_align igev_app_common)
set_target_properties(igev_align_app PROPERTIES OUTPUT_NAME igev_align)

# igev_synth: renders the synthetic MVS / stereo training sets and the demo scene (synthetic).
igev_add_executable(NAME igev_synth SRCS synth.cc LINK_LIBS igev_synthetic igev_app_common)

# igev_train: the C++ trainer of IGEV-MVS / IGEV-Stereo (training/, mvs/training, stereo/training)
# and the checkpoint exporter.
igev_add_executable(NAME igev_train SRCS train.cc
  LINK_LIBS igev_training igev_mvs_training igev_stereo_training igev_app_common)

if(TESTS_ENABLED)
  # Bad input: exit status exactly 1 and a message naming the missing flag or the file; a training
  # set that does not exist leaves no output folder behind.
  add_test(NAME apps/train_bad_input_test
    COMMAND sh -c "bin=$0; d=$1; \
expect() { want=$1; shift; out=$(\"$bin\" \"$@\" 2>&1); rc=$?; echo \"$out\"; \
[ $rc -eq 1 ] && echo \"$out\" | grep -q -- \"$want\" || { echo \"FAIL: $* gave $rc without '$want'\"; exit 1; }; }; \
expect 'igev_train: error: stereo: --data is required unless --eval' stereo --steps 5; \
expect 'igev_train: error: mvs: --out is required unless --eval' mvs --data \"$d/no_such_set\"; \
expect 'igev_train: error: stereo: --eval needs --val-data' stereo --eval --init-weights \"$d/no_such.ckpt\"; \
expect no_such_held_out_set stereo --eval --init-weights \"$d/no_such.ckpt\" --val-data \"$d/no_such_held_out_set\"; \
expect no_such_training_set stereo --data \"$d/no_such_training_set\" --out \"$d/train_bad_input_out\"; \
[ ! -e \"$d/train_bad_input_out\" ]"
            $<TARGET_FILE:igev_train> ${PROJECT_BINARY_DIR})
endif()

# Kept as a fragment: scripts/lib/gpu_project (the GPU build of the benchmarks) includes it too.
include(${CMAKE_CURRENT_SOURCE_DIR}/bench.cmake)

include(${CMAKE_CURRENT_SOURCE_DIR}/bench_stereo.cmake)

# IGEV-Stereo as an eval::StereoMethod (igev_eval_stereo, igev_eval_mvs).
igev_add_library(NAME igev_app_stereo_method SRCS igev_stereo_method.h igev_stereo_method.cc
  PUBLIC_LINK_LIBS igev_eval igev_stereo_matcher)
# igev_eval_stereo: stereo benchmark evaluation (eval/stereo_metrics_run.h) of OpenCV SGBM and
# IGEV-Stereo (--method sgbm|igev|both).
igev_add_executable(NAME igev_eval_stereo SRCS eval_stereo.cc
  LINK_LIBS igev_eval igev_app_stereo_method igev_checkpoint igev_report igev_app_common)

# igev_eval_mvs: IGEV-MVS, SGBM and IGEV-Stereo on rectified multi-view sets with ground truth
# (eval/multiview_eval.h); a test runs it on the shared tsukuba row.
igev_add_executable(NAME igev_eval_mvs SRCS eval_mvs.cc
  LINK_LIBS igev_app_stereo_method igev_mvs_pipeline igev_mvs_scene igev_checkpoint igev_report igev_app_common)
igev_add_test(NAME apps_eval_mvs_test CTEST_NAME apps/eval_mvs_test SRCS eval_mvs_test.cc
  LINK_LIBS igev_base nlohmann_json::nlohmann_json LABELS data)
if(TARGET apps_eval_mvs_test)
  add_dependencies(apps_eval_mvs_test igev_eval_mvs)
  target_compile_definitions(apps_eval_mvs_test PRIVATE IGEV_BIN_DIR="$<TARGET_FILE_DIR:igev_eval_mvs>")
endif()

# igev_bench_fusion: fusion peak memory and time against the number of views (analytic scene, no network).
igev_add_executable(NAME igev_bench_fusion SRCS bench_fusion.cc LINK_LIBS igev_fusion igev_synthetic igev_io igev_app_common)

# igev_report: report.html of a workspace or an evaluation folder (report/report.h), torch-free;
# apps/report_command_test runs it on the report fixture and checks its errors. The target is
# igev_report_command (igev_report is the library); the executable is bin/igev_report.
igev_add_executable(NAME igev_report_command SRCS report.cc LINK_LIBS igev_report igev_app_common)
set_target_properties(igev_report_command PROPERTIES OUTPUT_NAME igev_report)
if(TESTS_ENABLED)
  add_test(NAME apps/report_command_test
    COMMAND bash ${PROJECT_SOURCE_DIR}/report/report_command_test.sh $<TARGET_FILE:igev_report_command>
            $<TARGET_FILE:report_fixture_writer>
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endif()
