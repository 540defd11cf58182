<?xml version="1.0"?>
<!-- Lets roslaunch find minemap_ros: the build makes build/ros/minemap/ with this file, the
     launch files and a link to build/bin/minemap_ros (ROS_PACKAGE_PATH=build/ros). -->
<package format="2">
  <name>minemap</name>
  <version>0.1.0</version>
  <description>minemap's live node: RGB-D SLAM, occupancy map and feasible domain</description>
  <maintainer email="minemap@localhost">minemap</maintainer>
  <license>proprietary</license>
  <buildtool_depend>catkin</buildtool_depend>
</package>
