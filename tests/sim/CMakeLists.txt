minemap_test(sim_tests SOURCES world_test.cpp render_test.cpp DEPS minemap::sim)
