lapfov_test(test_app SOURCES test_cli.cpp DEPS lapfov::app)
