minemap_test(report_tests SOURCES run_report_test.cpp DEPS minemap::report LABELS report)
