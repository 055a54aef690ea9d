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
      # and ~/input/camera/<name>/camera_info. The default is the simulator's front camera
      # (remap '~/input/camera/camera_front/image/compressed:=/camera_front/image/compressed'
      # and '~/input/camera/camera_front/camera_info:=/camera_front/camera_info'). A frame
      # without a usable image runs LiDAR + map only. Empty: LiDAR only.
      cameras: [camera_front]
      # raw (sensor_msgs/Image) or compressed (sensor_msgs/CompressedImage).
      camera_transport: compressed
      # Largest |image stamp - sweep stamp| for an image to be used [s], 0..1.
      camera_tolerance_s: 0.05
      # /diagnostics period [s], (0, 60].
      diagnostics_period_s: 1.0
      # At most one warning per kind of problem per period [s], (0, 3600].
      warn_period_s: 5.0
      # TF, map and camera messages queued for the worker, 1..100000; only the newest image and
      # info of each camera and the newest map wait, and static TF and the map are dropped last.
      input_queue_depth: 1024
      # The same queue's bound in memory [MiB], 1..65536.
      input_queue_max_mib: 256
      # Largest DDS sample taken [MiB], 1..4095: a larger one is dropped while its fragments
      # arrive, before memory is set aside for it.
      max_sample_mib: 128
    # A map file read once at start, instead of the GridMap on ~/input/map.
    map:
      # A Lanelet2 .osm map in the `map` frame (Autoware's lanelet2_map.osm), rasterized into
      # the road and lane layers (and ground heights from the points' `ele`). Empty: none.
      lanelet2_path: ""
      # [latitude, longitude] of the map origin [deg], for maps whose nodes have lat/lon but no
      # local_x/local_y (projected on the tangent plane there). Empty: local_x/local_y only.
      lanelet2_origin_deg: []
      # Cell side of the rasterized layers [m], [0.05, 2].
      lanelet2_resolution_m: 0.25
      # Also subscribe ~/input/map/road and ~/input/map/lane (nav_msgs/OccupancyGrid, one
      # layer each, values 0-100) for map servers that publish occupancy grids.
      occupancy_grids: false
    # The detected boxes fitted to the newest sweep's returns: each box's edges that face the
    # sensor are moved onto the returns inside it, and car-like boxes over something taller
    # than a car scored down (docs/results.md, *Boxes fitted to the returns*).
    box_fit:
      enabled: true
      # Returns counted: this high above the ground and no higher [m].
      min_height_m: 0.3
      max_height_m: 2.5
      # Returns up to this far outside a box count as its own [m], 0..2.
      margin_m: 0.5
      # Fewer returns in a box leave it as it is.
      min_returns: 20
      # An edge goes to this outermost return (2 ignores one stray return), 1..min_returns.
      edge_rank: 2
      # The most an edge moves [m], 0..3.
      max_shift_m: 0.8
      # The heading is turned by up to this much [deg], 0..20, to where the returns lie
      # closest to two edges (an L); 0 keeps the network's.
      max_turn_deg: 5.0
      # A detection the classification head calls a car whose returns stand, without a gap,
      # taller than this [m], above min_height_m (a wall, a hedge), has its score multiplied by
      # too_tall_score_factor, 0..1 (1 keeps it), unless the head gives it at least
      # tall_class_probability, 0..1, of a van, truck or bus.
      car_top_m: 2.0
      tall_class_probability: 0.7
      too_tall_score_factor: 0.2
    # Tracking of the predicted actors across frames (ids in ~/output/actors, UUIDs in
    # ~/output/objects, ~/output/tracked_objects).
    tracker:
      # Largest distance from a track's predicted centre to a detection's [m], (0, 50].
      gate_m: 5.0
      # Matches before a track is confirmed (published in ~/output/tracked_objects), 1..100.
      birth_hits: 2
      # A confirmed track dies after this many frames without a match, 0..1000 ...
      max_misses: 2
      # ... or once unmatched for this long [s], [0, 60].
      max_coast_s: 0.25
      # Detections below this score start no track, [0, 1] (0.1: the decoder's threshold, so
      # every published actor has one).
      min_birth_score: 0.1
      # Weight of the newest finite difference in velocity and yaw rate, (0, 1].
      velocity_smoothing: 0.5
      # Most live tracks, 1..4096.
      max_tracks: 256
