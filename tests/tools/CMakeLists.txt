lapfov_test(test_tools SOURCES test_import_sequence.cpp test_inspect_sequence.cpp
  DEPS lapfov::data opencv_imgcodecs HDF5::HDF5 LABELS integration)
add_dependencies(test_tools import_sequence synth_phantom inspect_sequence)
