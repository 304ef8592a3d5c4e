# Stereo benchmarks (no LibTorch): metrics (EPE, bad-t, D1 in the KITTI and the authors' sense),
# ground-truth readers and folder layouts, the OpenCV SGBM baseline and the multi-pair runner with
# its reports. Included by eval.cmake; the sources join the igev_eval library.
target_sources(igev_eval PRIVATE
  stereo_metrics.h stereo_metrics.cc
  stereo_datasets.h stereo_datasets.cc
  sgbm.h sgbm.cc
  stereo_metrics_run.h stereo_metrics_run.cc
  multiview_eval.h multiview_eval.cc)

igev_add_test(NAME eval_stereo_metrics_test CTEST_NAME eval/stereo_metrics_test
  SRCS stereo_metrics_test.cc LINK_LIBS igev_eval)
igev_add_test(NAME eval_stereo_datasets_test CTEST_NAME eval/stereo_datasets_test
  SRCS stereo_datasets_test.cc LINK_LIBS igev_eval LABELS data)
igev_add_test(NAME eval_sgbm_test CTEST_NAME eval/sgbm_test
  SRCS sgbm_test.cc LINK_LIBS igev_eval LABELS data)
igev_add_test(NAME eval_stereo_metrics_run_test CTEST_NAME eval/stereo_metrics_run_test
  SRCS stereo_metrics_run_test.cc LINK_LIBS igev_eval nlohmann_json::nlohmann_json LABELS data)
igev_add_test(NAME eval_multiview_eval_test CTEST_NAME eval/multiview_eval_test
  SRCS multiview_eval_test.cc LINK_LIBS igev_eval LABELS data)
