# Twelfth stage: `itx train --init-weights <eighth stage> --params
# params/compact_stage12.param.yaml`: the eighth stage's recipe (augmentation, rate 0.0001, a
# fresh optimizer, the same 512 x 4 frames in another order, seed 12) for 900 steps. The base of
# the thirteenth stage, which adds the camera stream (params/compact_stage13.param.yaml).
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
      steps: 900
      batch_size: 2
      learning_rate: 0.0001
      warmup_steps: 50
      final_lr_fraction: 0.05
      grad_clip_norm: 10.0
      seed: 12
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
