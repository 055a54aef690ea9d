# Deployment parameters of the interaction_transformer node (ROS 2 parameter file).
#   itx node --ros-args --params-file params/node.yaml -r '~/input/pointcloud:=/lidar/top'
# The model-tied BEV and sweep settings come with the weights (their config.json). Any key can
# be overridden with `-p node.KEY:=VALUE`.
/**:
  ros__parameters:
    node:
      # Model weights (`config.json` beside them); without the file the node runs the front end only (no ~/output/*).
      weights: weights/compact/model.bpk
      # Optional: a parameter file with `bev` and `sweeps` sections, which must match the
      # weights (without weights it configures the front end alone). Unset: the weights' own.
      # perception_params: params/compact.param.yaml
      # Camera names: each subscribes ~/input/camera/<name>/image (or image/compressed)
      # and ~/input/camera/<name>/camera_info. Empty: LiDAR only.
      cameras: []
      # raw (sensor_msgs/Image) or compressed (sensor_msgs/CompressedImage).
      camera_transport: raw
      # Largest |image stamp - sweep stamp| for an image to be used [s], 0..1.
      camera_tolerance_s: 0.05
      # /diagnostics period [s], (0, 60].
      diagnostics_period_s: 1.0
      # At most one warning per kind of problem per period [s], (0, 3600].
      warn_period_s: 5.0
      # TF, map and camera messages queued for the worker, 1..100000.
      input_queue_depth: 1024
