# Sixth stage of the committed compact weights: `itx train --init-weights <fifth stage>
# --params params/compact_stage6.param.yaml` keeps the fifth stage's settings (peak learning
# rate 0.0003, warm-up over 100 steps, cosine to 5 %, a fresh optimizer) on twice its frames,
# 1024 x 4 (held sparse in memory), over 3000 steps: at the lowered rate more
# distinct frames raised validation AP again (docs/results.md). weights/compact/train.log has
# the whole history.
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
      steps: 3000
      batch_size: 2
      learning_rate: 0.0003
      warmup_steps: 100
      final_lr_fraction: 0.05
      grad_clip_norm: 10.0
      seed: 0
      train_scenes: 1024
      val_scenes: 2
      frames_per_scene: 4
      # all, or interact: only the frames around blocking events (the test-interact rule).
      frame_selection: all
      scene_warmup_s: 20.0
      ground_truth_actor_steps: 500
      checkpoint_every: 200
