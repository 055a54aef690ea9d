<!-- The interaction_transformer node as ROS 2 launches perception nodes:
       ros2 launch launch/interaction_transformer.launch.xml input_pointcloud:=/sensing/lidar/pointcloud
     `itx` must be on PATH (cargo install, from the repository, puts it there). The weights and the
     parameter file are found relative to the directory the launch is started from, or given
     as arguments. The remapped names are the node's own topics (docs/node.md); the process is
     restarted if it exits. -->
<launch>
  <arg name="namespace" default="/perception" description="namespace of the node"/>
  <arg name="input_pointcloud" default="/lidar/points" description="sensor_msgs/PointCloud2 sweeps"/>
  <arg name="input_map" default="/map" description="grid_map_msgs/GridMap of drivable area and lanes"/>
  <arg name="lanelet2_map" default="" description="a Lanelet2 .osm map in the map frame, used instead of input_map; empty: none"/>
  <arg name="input_camera_front_image" default="/camera_front/image/compressed" description="sensor_msgs/CompressedImage of the front camera (node.cameras: camera_front in params/node.yaml)"/>
  <arg name="input_camera_front_info" default="/camera_front/camera_info" description="sensor_msgs/CameraInfo of the front camera"/>
  <arg name="output_objects" default="/perception/object_recognition/objects" description="autoware_perception_msgs/PredictedObjects"/>
  <arg name="params_file" default="params/node.yaml" description="the node's parameter file"/>
  <arg name="weights" default="weights/compact/model.bpk" description="model weights, config.json beside them"/>

  <executable name="interaction_transformer" output="screen" respawn="true" respawn_delay="2.0"
              cmd="itx node --ros-args -r __ns:=$(var namespace) --params-file $(var params_file) -p node.weights:=$(var weights) -p map.lanelet2_path:=$(var lanelet2_map) -r ~/input/pointcloud:=$(var input_pointcloud) -r ~/input/map:=$(var input_map) -r ~/input/camera/camera_front/image/compressed:=$(var input_camera_front_image) -r ~/input/camera/camera_front/camera_info:=$(var input_camera_front_info) -r ~/output/objects:=$(var output_objects)"/>
</launch>
