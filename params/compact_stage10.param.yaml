# A tenth stage, tried on the committed weights (docs/results.md, *Real labelled LiDAR
# frames*): `itx train --init-weights weights/compact --params params/compact_stage10.param.yaml`,
# the eighth stage's settings (augmentation, HDL-32E, peak rate 0.0001, warm-up over 50 steps,
# cosine to 5 %, a fresh optimizer, 512 x 4 frames) on training worlds with roadside clutter and
# see-through foliage and glass (`train.world`), 1200 steps. A tenth fewer false positives on
# the KITTI frames, no more vehicles found at one per frame, 3 points of test-split AP lost.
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
      steps: 1200
      batch_size: 2
      learning_rate: 0.0001
      warmup_steps: 50
      final_lr_fraction: 0.05
      grad_clip_norm: 10.0
      seed: 10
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
      # Hedges, bushes, low walls and fences behind the sidewalks; rays enter foliage, fences
      # and car windows (src/sim/world.rs, WorldConfig). Validation keeps the splits' world.
      world:
        roadside: true
        see_through: true
