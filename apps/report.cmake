# igev_report: report.html of a workspace or an evaluation folder (report/report.h), torch-free;
# apps/report_command_test runs it on the report fixture and checks its errors. The target is
# igev_report_command (igev_report is the library); the executable is bin/igev_report.
if(TARGET igev_report)
  igev_add_executable(NAME igev_report_command SRCS report.cc LINK_LIBS igev_report igev_app_common)
  set_target_properties(igev_report_command PROPERTIES OUTPUT_NAME igev_report)
  if(TESTS_ENABLED AND TARGET report_fixture_writer)
    add_test(NAME apps/report_command_test
      COMMAND bash ${PROJECT_SOURCE_DIR}/report/report_command_test.sh $<TARGET_FILE:igev_report_command>
              $<TARGET_FILE:report_fixture_writer>
      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  endif()
endif()
