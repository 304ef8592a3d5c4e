# Stereo benchmarks (no LibTorch): metrics (EPE, bad-t, D1 in the KITTI and the authors' sense),
# ground-truth readers and folder layouts, the OpenCV SGBM baseline and the multi-pair runner with
# its reports. Included by eval.cmake; the sources join the igev_eval library.
target_sources(igev_eval PRIVATE
  stereo_metrics.h stereo_metrics.cc
  stereo_datasets.h stereo_datasets.cc
  sgbm.h sgbm.cc
  stereo_metrics_run.h stereo_metrics_run.cc)
