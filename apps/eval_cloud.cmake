# igev_eval_cloud: a point cloud against a ground-truth cloud (eval/cloud_eval.h): precision, recall and
# F-score at distance thresholds, accuracy and completeness.
if(TARGET igev_eval)
  igev_add_executable(NAME igev_eval_cloud SRCS eval_cloud.cc LINK_LIBS igev_eval igev_app_common)
endif()
