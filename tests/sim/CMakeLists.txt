lapfov_test(test_sim SOURCES test_renderer.cpp test_tip_sensor.cpp DEPS lapfov::sim lapfov::data)
