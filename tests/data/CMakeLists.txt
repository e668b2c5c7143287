lapfov_test(test_data SOURCES test_sequence.cpp DEPS lapfov::data HDF5::HDF5)
