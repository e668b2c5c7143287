# The runtime layer's pieces: run log and report on a known log, the tip step's gating, the
# rendered source, the typed config, and a short closed loop through Deployment.
lapfov_test(test_runtime
  SOURCES test_run_log.cpp test_tip_step.cpp test_deployment.cpp
  DEPS lapfov::runtime Threads::Threads LABELS unit)
