# igev_bench_stereo: IGEV-Stereo speed and peak memory per stage on synthetic pairs.
if(TARGET igev_stereo_net AND TARGET igev_state_dict)
  igev_add_executable(NAME igev_bench_stereo SRCS bench_stereo.cc
    LINK_LIBS igev_stereo_net igev_state_dict igev_app_common nlohmann_json::nlohmann_json)
endif()
