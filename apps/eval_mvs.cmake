# igev_eval_mvs: IGEV-MVS, SGBM and IGEV-Stereo on rectified multi-view sets with ground truth
# (eval/multiview_eval.h); a test runs it on the shared tsukuba row.
if(TARGET igev_app_stereo_method AND TARGET igev_mvs_pipeline)
  igev_add_executable(NAME igev_eval_mvs SRCS eval_mvs.cc
    LINK_LIBS igev_app_stereo_method igev_mvs_pipeline igev_mvs_scene igev_checkpoint igev_report igev_app_common)
  igev_add_test(NAME apps_eval_mvs_test CTEST_NAME apps/eval_mvs_test SRCS eval_mvs_test.cc
    LINK_LIBS igev_base nlohmann_json::nlohmann_json LABELS data)
  if(TARGET apps_eval_mvs_test)
    add_dependencies(apps_eval_mvs_test igev_eval_mvs)
    target_compile_definitions(apps_eval_mvs_test PRIVATE IGEV_BIN_DIR="$<TARGET_FILE_DIR:igev_eval_mvs>")
  endif()
endif()
