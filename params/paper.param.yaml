# The paper's input representation (Li et al., IROS 2020, §III-A and §IV, nuScenes setting):
# 0.156 m voxels, 100 m x 100 m around the ego vehicle (nuScenes: 50 m around ego),
# 10 sweeps = 0.5 s of 20 Hz LiDAR. The paper does not state its Z binning; 0.5 m bins from
# 0.5 m below to 3.5 m above the ground are our choice.
/**:
  ros__parameters:
    bev:
      grid:
        x_min_m: -50.0
        x_max_m: 50.0
        y_min_m: -50.0
        y_max_m: 50.0
        resolution_m: 0.15625
      z_min_m: -0.5
      z_max_m: 3.5
      z_bin_m: 0.5
      max_sweeps: 10
      map_channels: true
      default_ground_z_m: 0.0
    sweeps:
      fixed_frame: map
      base_frame: base_link
    model:
      preset: paper
      prediction_weight: 1.0
      max_actors_per_sample: 128
    train:
      steps: 2000
      batch_size: 2
      learning_rate: 0.001
      warmup_steps: 100
      final_lr_fraction: 0.05
      grad_clip_norm: 10.0
      seed: 0
      train_scenes: 32
      val_scenes: 2
      frames_per_scene: 4
      # all, or interact: only the frames around blocking events (the test-interact rule).
      frame_selection: all
      scene_warmup_s: 20.0
      ground_truth_actor_steps: 500
      checkpoint_every: 200
