# The toolkit's fast image recipe: `nsr --config-name volsdf_fast` learns the lego as VolSDF does (the same
# outputs as `volsdf`), with instant-NGP's capacity layout: a multiresolution hash grid over the scene box feeds
# small MLPs, so a sample costs a few table lookups instead of a 6 x 128 network.
seed: 1
type: train_images

data:
  image_size: [128, 128]
  dataset_path: lego
  data_dir: ""
  split: train
  num_views: null
  holdout_every: 8
  bounds: [[-1.5, -1.5, -1.5], [1.5, 1.5, 1.5]]

renderer:
  type: volume_sdf
  chunk_size: 32768
  white_background: false
  # A dense interior: the light stops within a few samples of the zero level set, so the colour is learned at the
  # surface (10 minutes on the lego: 27.4 dB against 26.0 at alpha 20; see docs/benchmarks.md).
  alpha: 100.0
  beta: 0.05
  learn_beta: true
  beta_min: 1.0e-3

sampler:
  type: stratified
  n_pts_per_ray: 192
  min_depth: 2.0
  max_depth: 6.0
  n_importance: 0
  skip_empty: true
  skip_below: 1.0e-3
  skip_behind: 1.0e-3
  occupancy_interval: 16
  # Each step draws as many rays as kept about this many samples the step before.
  samples_per_step: 32768

training:
  num_epochs: 100000
  batch_size: 2048
  lr: 0.01
  lr_scheduler_step_size: 500
  lr_scheduler_gamma: 0.5
  lr_warmup_steps: 100
  pretrain_iters: 0
  init:
    type: geometric
    radius: 0.8
  render_interval: 0
  checkpoint_interval: 25
  # Also every 500 steps (about 2.5 minutes at 128 x 128), inside the 22-second epochs too: a killed run loses
  # at most that much.
  checkpoint_every_steps: 500
  checkpoint_dir: ""
  resume: false
  max_seconds: 1800
  eval_at_seconds: []
  eval_every_steps: null
  health_factor: 100.0
  health_window: 50
  inter_weight: 0.0
  eikonal_weight: 0.1
  bounds: [[-1.5, -1.5, -1.5], [1.5, 1.5, 1.5]]
  mesh_resolution: 128

implicit_function:
  type: neural_surface
  n_harmonic_functions_xyz: 0
  n_layers_distance: 1
  n_hidden_neurons_distance: 64
  append_distance: []
  feature_width: 15
  n_layers_color: 2
  n_hidden_neurons_color: 64
  append_color: []
  n_harmonic_functions_dir: 4
  hash_grid:
    n_levels: 16
    n_features_per_level: 2
    log2_hashmap_size: 16
    base_resolution: 16
    per_level_scale: 1.26
    # Coarse to fine: 4 levels learn at first, one more every 50 steps.
    start_levels: 4
    level_every_steps: 50
