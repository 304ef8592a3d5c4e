# igev_stereo_training: the IGEV-Stereo training task (stereo_task.h) and its data sets
# (stereo_dataset.h: Scene Flow, KITTI, Middlebury, torch-free), for the generic loop in training/.
igev_add_library(NAME igev_stereo_training
  SRCS
    stereo_dataset.h stereo_dataset.cc
    stereo_task.h stereo_task.cc
  PUBLIC_LINK_LIBS igev_training igev_io igev_base ${OpenCV_LIBS}
  PRIVATE_LINK_LIBS igev_stereo_net igev_core ${TORCH_LIBRARIES})

igev_add_test(NAME igev_stereo_training_train_step_test CTEST_NAME stereo/training/train_step_test
  SRCS train_step_test.cc
  LINK_LIBS igev_training igev_stereo_net igev_state_dict ${TORCH_LIBRARIES}
  LABELS data)
