# One folder per pipeline stage, in pipeline order; each builds minemap::<folder>.
set(modules core geometry io cloud eval report sim calib depth slam occupancy feasible pipeline)
if(MINEMAP_FUZZ)  # the parsers' modules and what they stand on
  set(modules core geometry io cloud sim occupancy feasible slam)
endif()
if(MINEMAP_ROS1_FOUND)
  list(APPEND modules ros1)  # the ROS 1 adapter: only apps and tests use it
endif()
foreach(module ${modules})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
