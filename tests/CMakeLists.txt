include(GoogleTest)

# Shared helpers: the path of ../shared/data and the skip-or-fail rule for it.
add_library(minemap_test_support INTERFACE)
target_include_directories(minemap_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(minemap_test_support INTERFACE
  MINEMAP_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data"
  MINEMAP_CLI_PATH="$<TARGET_FILE:minemap>")
target_link_libraries(minemap_test_support INTERFACE GTest::gtest)

set(test_modules geometry io cloud eval report sim calib depth slam occupancy feasible pipeline e2e)
if(MINEMAP_ROS1_FOUND)
  list(APPEND test_modules ros1)  # label ros
endif()
foreach(module ${test_modules})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
