lapfov_test(test_tools SOURCES test_import_sequence.cpp DEPS lapfov::data opencv_imgcodecs LABELS integration)
add_dependencies(test_tools import_sequence synth_phantom)
