# The ROS 1 adapter (built only when ROS 1 is found): rosbags as recordings, messages to and
# from the library's types. Nothing below this module includes a ROS header.
minemap_module(ros1
  SOURCES image_messages.cpp bag_recording.cpp bag_writer.cpp
  DEPS minemap::io minemap::geometry opencv_core opencv_imgproc minemap_ros1_bag spdlog::spdlog)
minemap_ros1_cxx17(minemap_ros1)
