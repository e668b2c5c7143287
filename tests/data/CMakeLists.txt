lapfov_test(test_data SOURCES test_sequence.cpp DEPS lapfov::data HDF5::HDF5)
target_include_directories(test_data PRIVATE ${PROJECT_SOURCE_DIR}/tests)
