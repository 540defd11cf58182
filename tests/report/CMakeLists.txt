minemap_test(report_tests SOURCES run_report_test.cpp DEPS minemap::report opencv_imgcodecs LABELS report)
# Headless chromium (software WebGL) loads report.html: about 10 s, in the default test run.
minemap_test(report_browser_tests SOURCES browser_test.cpp
  DEPS minemap::report opencv_imgcodecs
  LABELS report
  TIMEOUT 120)
