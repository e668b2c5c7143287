# The layers of SPEC §2, in dependency order. Every source list is explicit: a missing file is a
# CMake error, never a silently dropped target.
add_subdirectory(core)
add_subdirectory(data)
add_subdirectory(control)
add_subdirectory(sim)
add_subdirectory(app)
add_subdirectory(robot)
add_subdirectory(planning)
if(LAPFOV_WITH_TORCH)
  add_subdirectory(perception)
  add_subdirectory(runtime)
endif()
