<!-- minemap_ros with its defaults (docs/ros.md): ROS_PACKAGE_PATH=$PWD/build/ros roslaunch minemap minemap.launch
     Remap the topics to your camera driver's, e.g.
     roslaunch minemap.launch rgb_topic:=/camera/color/image_raw depth_topic:=/camera/aligned_depth_to_color/image_raw camera_info_topic:=/camera/color/camera_info -->
<launch>
  <arg name="rgb_topic" default="/camera/rgb/image_color" />
  <arg name="depth_topic" default="/camera/depth/image" />
  <arg name="camera_info_topic" default="/camera/rgb/camera_info" />
  <arg name="camera" default="" />   <!-- a rig file or tum-fr1; empty: the CameraInfo -->
  <arg name="vehicle" default="" />  <!-- e.g. $(env PWD)/config/vehicles/shuttle-car.yaml -->
  <arg name="save_folder" default="$(env PWD)/minemap-maps" />

  <node name="minemap" pkg="minemap" type="minemap_ros" output="screen" required="true">
    <param name="rgb_topic" value="$(arg rgb_topic)" />
    <param name="depth_topic" value="$(arg depth_topic)" />
    <param name="camera_info_topic" value="$(arg camera_info_topic)" />
    <param name="camera" value="$(arg camera)" />
    <param name="max_difference" value="0.02" />
    <param name="map_frame" value="map" />
    <param name="camera_frame" value="camera" />
    <param name="vehicle" value="$(arg vehicle)" />
    <param name="resolution" value="0.05" />
    <param name="occupancy_every" value="3" />
    <param name="filters" value="default" />
    <param name="single_threaded" value="false" />
    <param name="loop_closing" value="true" />
    <param name="queue" value="3" />
    <param name="map_period" value="1.0" />
    <param name="floor_period" value="5.0" />
    <param name="save_folder" value="$(arg save_folder)" />
    <param name="save_on_exit" value="true" />
  </node>
</launch>
