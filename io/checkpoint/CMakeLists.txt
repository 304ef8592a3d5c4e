# igev_checkpoint: PyTorch checkpoint (zip + pickle) reader and writer, standard library only.
igev_add_library(NAME igev_checkpoint
  SRCS torch_archive.h torch_archive.cc torch_archive_writer.cc
       zip_archive.h zip_archive.cc pickle_vm.h pickle_vm.cc
  PUBLIC_LINK_LIBS igev_base)

igev_add_test(NAME igev_io_torch_archive_test CTEST_NAME io/torch_archive_test
  SRCS torch_archive_test.cc
  LINK_LIBS igev_checkpoint)
