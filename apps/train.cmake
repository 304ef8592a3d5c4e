# igev_train: the C++ trainer of IGEV-MVS / IGEV-Stereo and the checkpoint exporter (mvs/training).
if(TARGET igev_training)
  igev_add_executable(NAME igev_train SRCS train.cc LINK_LIBS igev_training igev_app_common)

  if(TESTS_ENABLED)
    # Bad input: exit status exactly 1 and a message naming the missing flag or the file; a training
    # set that does not exist leaves no output folder behind.
    add_test(NAME apps/train_bad_input_test
      COMMAND sh -c "bin=$0; d=$1; \
expect() { want=$1; shift; out=$(\"$bin\" \"$@\" 2>&1); rc=$?; echo \"$out\"; \
  [ $rc -eq 1 ] && echo \"$out\" | grep -q -- \"$want\" || { echo \"FAIL: $* gave $rc without '$want'\"; exit 1; }; }; \
expect 'igev_train: error: stereo: --data is required unless --eval' stereo --steps 5; \
expect 'igev_train: error: mvs: --out is required unless --eval' mvs --data \"$d/no_such_set\"; \
expect 'igev_train: error: stereo: --eval needs --val-data' stereo --eval --init-weights \"$d/no_such.ckpt\"; \
expect no_such_held_out_set stereo --eval --init-weights \"$d/no_such.ckpt\" --val-data \"$d/no_such_held_out_set\"; \
expect no_such_training_set stereo --data \"$d/no_such_training_set\" --out \"$d/train_bad_input_out\"; \
[ ! -e \"$d/train_bad_input_out\" ]"
              $<TARGET_FILE:igev_train> ${PROJECT_BINARY_DIR})
  endif()
endif()
