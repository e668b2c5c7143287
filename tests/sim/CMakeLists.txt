lapfov_test(test_sim SOURCES test_renderer.cpp DEPS lapfov::sim lapfov::data)
