# One folder per pipeline stage, in pipeline order; each builds minemap::<folder>.
foreach(module core geometry io cloud eval report sim calib depth slam occupancy feasible pipeline)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
