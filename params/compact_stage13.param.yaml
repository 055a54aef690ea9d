# Thirteenth stage, the committed compact weights: `itx train --init-weights <twelfth stage>
# --params params/compact_stage13.param.yaml`: a camera stream added to the twelfth stage's
# LiDAR + map weights, which are kept; the image stream fresh and the fusion's output zeroed,
# so training starts from the twelfth stage's detections. The eighth stage's augmentation
# plus camera dropout and jitter, peak rate 0.0002, a fresh optimizer, 400 steps on 200 x 4
# frames, seed 13 (docs/results.md, *The camera stream*).
# params/compact_stage13_lidar.param.yaml is its LiDAR + map control: the same run without
# the camera.
/**:
  ros__parameters:
    bev:
      grid:
        x_min_m: -51.2
        x_max_m: 51.2
        y_min_m: -51.2
        y_max_m: 51.2
        resolution_m: 0.4
      z_min_m: -0.5
      z_max_m: 3.5
      z_bin_m: 1.0
      max_sweeps: 10
      map_channels: true
      default_ground_z_m: 0.0
    sweeps:
      fixed_frame: map
      base_frame: base_link
    model:
      preset: compact
      prediction_weight: 1.0
      box_weight: 3.0
      max_actors_per_sample: 128
      # The camera stream (§III-B): ResNet-18 at width 32 with a 32-channel FPN on the front
      # camera resized to 320 x 180 px, the fastest stream measured in docs/performance.md.
      camera:
        input_width_px: 320
        input_height_px: 180
        base_width: 32
        output_channels: 32
    train:
      steps: 400
      batch_size: 2
      learning_rate: 0.0002
      warmup_steps: 50
      final_lr_fraction: 0.05
      grad_clip_norm: 10.0
      seed: 13
      train_scenes: 200
      val_scenes: 2
      frames_per_scene: 4
      # all, or interact: only the frames around blocking events (the test-interact rule).
      frame_selection: all
      scene_warmup_s: 20.0
      ground_truth_actor_steps: 0
      checkpoint_every: 200
      augment:
        map_dropout: 0.5
        lateral_flip: 0.5
        sweep_dropout: 0.3
        cell_dropout: 0.3
        cell_dropout_max_rate: 0.5
        fov_crop: 0.1
        fov_crop_deg: 90.0
        # The camera missing in 30 % of the examples, so the same weights run LiDAR + map only
        # when it is; its mounting off by up to 0.5 deg and 5 cm in the rest.
        camera_dropout: 0.3
        camera_jitter_deg: 0.5
        camera_jitter_m: 0.05
