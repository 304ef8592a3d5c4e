# igev_eval_stereo: stereo benchmark evaluation (eval/stereo_metrics_run.h) of OpenCV SGBM and, when
# the stereo controller library exists, IGEV-Stereo (--method igev|both). With
# -DIGEV_EVAL_STEREO_WITH_IGEV=OFF the command is SGBM-only and links no LibTorch (fast to build).
option(IGEV_EVAL_STEREO_WITH_IGEV "Link IGEV-Stereo (igev_stereo_matcher) into igev_eval_stereo" ON)
if(TARGET igev_eval AND TARGET igev_stereo_matcher)
  # IGEV-Stereo as an eval::StereoMethod (igev_eval_stereo, igev_eval_mvs).
  igev_add_library(NAME igev_app_stereo_method SRCS igev_stereo_method.h igev_stereo_method.cc
    PUBLIC_LINK_LIBS igev_eval igev_stereo_matcher)
endif()
if(TARGET igev_eval)
  igev_add_executable(NAME igev_eval_stereo SRCS eval_stereo.cc LINK_LIBS igev_eval igev_checkpoint igev_report
    igev_app_common)
  if(IGEV_EVAL_STEREO_WITH_IGEV AND TARGET igev_stereo_matcher)
    target_link_libraries(igev_eval_stereo PRIVATE igev_app_stereo_method)
    target_compile_definitions(igev_eval_stereo PRIVATE IGEV_HAVE_STEREO_MATCHER=1)
  endif()
endif()
