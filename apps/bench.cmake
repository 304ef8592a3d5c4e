# igev_bench: IGEV-MVS speed and peak memory per stage on synthetic inputs (apps/bench_mvs.cc).
if(TARGET igev_mvs_net AND TARGET igev_state_dict)
  igev_add_executable(NAME igev_bench SRCS bench_mvs.cc
    LINK_LIBS igev_mvs_net igev_state_dict igev_app_common nlohmann_json::nlohmann_json)
endif()
