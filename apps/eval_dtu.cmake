# igev_eval_dtu: DTU point-cloud evaluation (eval/dtu_eval_run.h); igev_bench_dtu_eval: its speed and
# memory on a synthetic DTU-size scan (3 M STL + 10 M prediction points by default).
if(TARGET igev_eval)
  igev_add_executable(NAME igev_eval_dtu SRCS eval_dtu.cc LINK_LIBS igev_eval igev_report igev_app_common)
  igev_add_executable(NAME igev_bench_dtu_eval SRCS bench_dtu_eval.cc
    LINK_LIBS igev_eval igev_app_common nlohmann_json::nlohmann_json)
endif()
