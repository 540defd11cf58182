minemap_test(eval_tests SOURCES trajectory_metrics_test.cpp map_metrics_test.cpp DEPS minemap::eval minemap::io)
