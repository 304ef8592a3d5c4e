# pipeline/resume_test: SIGKILL the MVS pipeline at several points, rerun, compare with an uninterrupted
# run (tests/resume/resume_test.sh). Needs the apps igev_synth and igev_mvs and the fixture weights.
# (Not in IGEV_NETWORK_ONLY builds: there is no pipeline to resume, and no igev_io.)
if(TESTS_ENABLED AND TARGET igev_mvs AND TARGET igev_synth AND TARGET igev_io)
  igev_add_executable(NAME igev_resume_check SRCS resume_check.cc LINK_LIBS igev_io nlohmann_json::nlohmann_json)
  add_test(NAME pipeline/resume_test
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/resume_test.sh $<TARGET_FILE:igev_synth> $<TARGET_FILE:igev_mvs>
            $<TARGET_FILE:igev_resume_check>
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(pipeline/resume_test PROPERTIES LABELS data SKIP_RETURN_CODE 77 TIMEOUT 1800
    ENVIRONMENT "IGEV_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endif()
