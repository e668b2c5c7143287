# Inputs the fuzz targets (fuzz/) found, each refused as bad input: one test per finding.
lapfov_test(test_fuzz_findings SOURCES test_fuzz_findings.cpp DEPS lapfov::data HDF5::HDF5)
