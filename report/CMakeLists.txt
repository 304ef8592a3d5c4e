# igev_report: report.html of a workspace (3-D viewer, gallery, the run's figures) and of the
# evaluations (sortable tables with error maps or clouds); torch-free, on igev_io and igev_mvs_scene (the output layout of depth_outputs.h). The page's own
# script and style (assets/) are compiled in; three.js comes from Debian's libjs-three at run time.
set(IGEV_REPORT_ASSETS ${CMAKE_CURRENT_SOURCE_DIR}/assets/report.js ${CMAKE_CURRENT_SOURCE_DIR}/assets/report.css)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/report_assets.cc
  COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/report_assets.cc
          -DJS=${CMAKE_CURRENT_SOURCE_DIR}/assets/report.js -DCSS=${CMAKE_CURRENT_SOURCE_DIR}/assets/report.css
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake
  DEPENDS ${IGEV_REPORT_ASSETS} ${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake
  COMMENT "Embedding the report page assets")
igev_add_library(NAME igev_report
  SRCS report.h html.h html.cc cloud_pack.h cloud_pack.cc report_util.h report_util.cc workspace_parts.h workspace_report.cc workspace_page.cc
       eval_report.cc ${CMAKE_CURRENT_BINARY_DIR}/report_assets.cc
  PUBLIC_LINK_LIBS igev_io igev_mvs_scene nlohmann_json::nlohmann_json)

if(TESTS_ENABLED)
  # Test support: the analytic workspace and evaluation folders the tests (and the README screenshot)
  # use, and the headless-Chromium runner and judges.
  igev_add_library(NAME igev_report_fixture SRCS report_fixture.h report_fixture.cc browser_check.h browser_check.cc
    PUBLIC_LINK_LIBS igev_report igev_io nlohmann_json::nlohmann_json)
  igev_add_executable(NAME report_fixture_writer SRCS fixture_writer.cc LINK_LIBS igev_report_fixture)
  igev_add_test(NAME report_test CTEST_NAME report/report_test SRCS report_test.cc
    LINK_LIBS igev_report igev_report_fixture)
  # Headless Chromium opens the fixture's pages (label "browser"); skips without chromium unless
  # IGEV_REQUIRE_SHARED=1 (CI), where a missing browser fails.
  igev_add_test(NAME report_browser_test CTEST_NAME report/browser_test SRCS browser_test.cc
    LINK_LIBS igev_report igev_report_fixture)
  if(TARGET report_browser_test)
    set_tests_properties(report/browser_test PROPERTIES LABELS browser TIMEOUT 300)
  endif()
endif()
