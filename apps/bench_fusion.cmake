# igev_bench_fusion: fusion peak memory and time against the number of views (analytic scene, no network).
igev_add_executable(NAME igev_bench_fusion SRCS bench_fusion.cc LINK_LIBS igev_fusion igev_io igev_app_common)
