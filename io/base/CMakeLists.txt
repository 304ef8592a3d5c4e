igev_add_library(NAME igev_base
  SRCS check.h check.cc logging.h logging.cc file_util.h file_util.cc parallel.h parallel.cc progress.h progress.cc random.h string_util.h string_util.cc
  PUBLIC_LINK_LIBS Threads::Threads)
