# Point cloud against a ground-truth cloud: precision, recall, F-score at distance thresholds (the
# Tanks and Temples / ETH3D arithmetic) and DTU-style accuracy / completeness means. Included by
# eval.cmake; the sources join the igev_eval library and reuse its thinning and KD-tree.
target_sources(igev_eval PRIVATE cloud_eval.h cloud_eval.cc)

igev_add_test(NAME eval_cloud_eval_test CTEST_NAME eval/cloud_eval_test
  SRCS cloud_eval_test.cc LINK_LIBS igev_eval nlohmann_json::nlohmann_json)
