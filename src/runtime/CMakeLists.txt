# Runtime layer (SPEC §2): the online pipeline deploy and the other online front ends share.
lapfov_library(runtime
  SOURCES run_log.cpp deploy_config.cpp sim_source.cpp tip_step.cpp deployment.cpp recorder.cpp
          deploy_report.cpp fault_injection.cpp
  PUBLIC_DEPS lapfov::core lapfov::data lapfov::sim lapfov::control lapfov::planning
              lapfov::robot lapfov::perception nlohmann_json::nlohmann_json opencv_core
  PRIVATE_DEPS opencv_imgproc opencv_videoio opencv_calib3d Threads::Threads)
