# igev_training: the C++ trainer of IGEV-MVS and IGEV-Stereo (datasets, augmentations, the authors'
# losses, AdamW, one-cycle LR, checkpoints with exact resume, logs). trainer.h, schedule.h,
# dtu_dataset.h, augment.h, train_log.h and random.h are torch-free.
igev_add_library(NAME igev_training
  SRCS
    random.h random.cc
    schedule.h schedule.cc
    augment.h augment.cc
    dtu_dataset.h dtu_dataset.cc
    stereo_dataset.h stereo_dataset.cc
    train_log.h train_log.cc
    losses.h losses.cc
    optimizer.h optimizer.cc
    train_task.h mvs_task.cc stereo_task.cc
    trainer.h trainer.cc
  PUBLIC_LINK_LIBS igev_io igev_base ${OpenCV_LIBS}
  PRIVATE_LINK_LIBS igev_mvs_net igev_state_dict igev_checkpoint nlohmann_json::nlohmann_json ${TORCH_LIBRARIES})
if(TARGET igev_stereo_net)
  target_link_libraries(igev_training PRIVATE igev_stereo_net)
  target_compile_definitions(igev_training PRIVATE IGEV_HAVE_STEREO_NET=1)
endif()

igev_add_test(NAME igev_training_schedule_test CTEST_NAME training/schedule_test
  SRCS schedule_test.cc
  LINK_LIBS igev_training)

igev_add_test(NAME igev_training_train_step_test CTEST_NAME training/train_step_test
  SRCS train_step_test.cc
  LINK_LIBS igev_training igev_mvs_net igev_state_dict ${TORCH_LIBRARIES}
  LABELS data)
if(TARGET igev_stereo_net)
  target_link_libraries(igev_training_train_step_test PRIVATE igev_stereo_net)
  target_compile_definitions(igev_training_train_step_test PRIVATE IGEV_HAVE_STEREO_NET=1)
endif()

if(TARGET igev_synthetic)
  igev_add_test(NAME igev_training_trainer_test CTEST_NAME training/trainer_test
    SRCS trainer_test.cc
    LINK_LIBS igev_training igev_synthetic igev_state_dict ${TORCH_LIBRARIES})
endif()
