# igev_synth: renders the synthetic MVS / stereo training sets and the demo scene (io/synthetic).
if(TARGET igev_synthetic)
  igev_add_executable(NAME igev_synth SRCS synth.cc LINK_LIBS igev_synthetic igev_app_common)
endif()
