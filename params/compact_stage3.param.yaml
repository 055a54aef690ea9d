# Third stage of the committed compact weights: `itx train --init-weights <second stage>
# --params params/compact_stage3.param.yaml` continues the model of compact_finetune.param.yaml
# on twice its training scenes again, with the box regression weighted 3 times (localization,
# not recall, held AP@0.7 back: it stayed at 23 % while AP@0.5 rose). Same architecture and
# input, a fresh optimizer and schedule. weights/compact/train.log has the whole history.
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
      steps: 4500
      batch_size: 2
      learning_rate: 0.001
      warmup_steps: 100
      final_lr_fraction: 0.05
      grad_clip_norm: 10.0
      seed: 0
      train_scenes: 256
      val_scenes: 2
      frames_per_scene: 4
      # all, or interact: only the frames around blocking events (the test-interact rule).
      frame_selection: all
      scene_warmup_s: 20.0
      ground_truth_actor_steps: 500
      checkpoint_every: 200
