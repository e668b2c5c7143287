lapfov_test(test_app SOURCES test_cli.cpp test_plot.cpp DEPS lapfov::app)
