# igev_mvs_training: the IGEV-MVS training task (mvs_task.h) and the DTU training layout's reader
# (dtu_dataset.h, torch-free), for the generic loop in training/.
igev_add_library(NAME igev_mvs_training
  SRCS
    dtu_dataset.h dtu_dataset.cc
    mvs_task.h mvs_task.cc
  PUBLIC_LINK_LIBS igev_training igev_io igev_base ${OpenCV_LIBS}
  PRIVATE_LINK_LIBS igev_mvs_net igev_core ${TORCH_LIBRARIES})

igev_add_test(NAME igev_mvs_training_dtu_dataset_test CTEST_NAME mvs/training/dtu_dataset_test
  SRCS dtu_dataset_test.cc
  LINK_LIBS igev_mvs_training)

igev_add_test(NAME igev_mvs_training_train_step_test CTEST_NAME mvs/training/train_step_test
  SRCS train_step_test.cc
  LINK_LIBS igev_training igev_mvs_net igev_state_dict ${TORCH_LIBRARIES}
  LABELS data)

igev_add_test(NAME igev_mvs_training_trainer_test CTEST_NAME mvs/training/trainer_test
  SRCS trainer_test.cc
  LINK_LIBS igev_mvs_training igev_training igev_mvs_net igev_synthetic igev_state_dict ${TORCH_LIBRARIES})
