# The runtime layer's pieces: run log and report on a known log, the tip step's gating, the
# rendered source, the typed config, a short closed loop through Deployment, injected faults.
lapfov_test(test_runtime
  SOURCES test_run_log.cpp test_tip_step.cpp test_deployment.cpp test_fault_injection.cpp
          test_recorder.cpp test_front_end.cpp test_inference.cpp
  DEPS lapfov::runtime Threads::Threads opencv_imgproc LABELS unit)
# deploy / servo_sim as processes: hard safety ceilings, SIGTERM / SIGKILL against a fake UR.
if(TARGET deploy AND TARGET servo_sim)
  lapfov_test(test_deploy_reliability
    SOURCES test_deploy_reliability.cpp
    DEPS lapfov::runtime lapfov::robot nlohmann_json::nlohmann_json Threads::Threads
    LABELS integration)
  add_dependencies(test_deploy_reliability deploy servo_sim)
endif()
# record_sequence as a process: warp_check on its recording, SIGKILL / SIGTERM, bad input.
if(TARGET record_sequence)
  lapfov_test(test_record_sequence SOURCES test_record_sequence.cpp
    DEPS lapfov::data lapfov::robot nlohmann_json::nlohmann_json Threads::Threads
    LABELS integration)
  add_dependencies(test_record_sequence record_sequence warp_check inspect_sequence)
endif()
