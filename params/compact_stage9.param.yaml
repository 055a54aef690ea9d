# A ninth stage that was tried and not shipped (docs/results.md, *Real labelled LiDAR frames*):
# `itx train --init-weights weights/compact --params params/compact_stage9.param.yaml`, the
# eighth stage's augmentation with each training scene simulated by a sensor drawn from the
# common datasheets' beam tables (`train.sensors`, src/sim/sensors.rs) at a mounting height of
# 1.5-2.1 m and up to 1 deg of roll and pitch, and vehicle sizes drawn around real datasets'
# class means (`train.vehicle_sizes: datasets`); peak rate 0.00015, warm-up over 50 steps,
# cosine to 5 %, a fresh optimizer, 512 x 4 frames, 1500 steps (about 72 min on two cores, 20
# of them caching the frames). It lowered the false positives on the KITTI frames by a third
# but found fewer of their vehicles, and lost AP on the simulator's test split.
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
    train:
      steps: 1500
      batch_size: 2
      learning_rate: 0.00015
      warmup_steps: 50
      final_lr_fraction: 0.05
      grad_clip_norm: 10.0
      seed: 9
      train_scenes: 512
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
      # A sensor and mounting per training scene (the simulator's HDL-32E and the KITTI
      # HDL-64E listed twice, so each is drawn 2/9 of the time); validation keeps the HDL-32E.
      sensors:
        models: [hdl32e, hdl32e, hdl64e, hdl64e, vlp32c, vlp16, os1_64, os1_128, pandar40p]
        mount_height_m: [1.5, 2.1]
        mount_tilt_deg: 1.0
      vehicle_sizes: datasets
