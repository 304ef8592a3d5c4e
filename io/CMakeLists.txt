add_subdirectory(base)
add_subdirectory(checkpoint)
if(IGEV_NETWORK_ONLY)
  return()
endif()

# igev_io: readers and writers of every file format the pipeline touches (no LibTorch).
# (sources listed below by the io owner)
