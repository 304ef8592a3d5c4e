# igev_training: the generic training loop of both networks (training/trainer.h): the task
# interface, AdamW, one-cycle LR, the authors' losses, augmentations, logs, checkpoints with exact
# resume, export and averaging. The networks' tasks are in mvs/training and stereo/training.
# trainer.h, schedule.h, augment.h, train_log.h and random.h are torch-free.
igev_add_library(NAME igev_training
  SRCS
    random.h random.cc
    schedule.h schedule.cc
    augment.h augment.cc
    train_log.h train_log.cc
    losses.h losses.cc
    optimizer.h optimizer.cc
    train_task.h
    trainer.h trainer.cc
  PUBLIC_LINK_LIBS igev_io igev_base ${OpenCV_LIBS}
  PRIVATE_LINK_LIBS igev_core igev_state_dict igev_checkpoint nlohmann_json::nlohmann_json ${TORCH_LIBRARIES})

igev_add_test(NAME igev_training_schedule_test CTEST_NAME training/schedule_test
  SRCS schedule_test.cc
  LINK_LIBS igev_training)
