# VolSDF on posed images (the course's part 3): `nsr --config-name volsdf` learns an SDF and a colour field from
# the NeRF-synthetic lego by volume rendering the SDF as a density, and writes images/part_3.gif (colour turntable),
# images/part_3_geometry.gif (the zero level set, sphere-traced), images/part_3.ply (its mesh),
# images/part_3_summary.json (losses, time, the PSNR timeline on held-out views) and checkpoints.
# The values are the course's (SPEC section 1); every 8th view is held out for the PSNR timeline.
seed: 1
type: train_images

data:
  image_size: [128, 128]
  # Relative to data_dir; data_dir empty = $NSR_DATA, else ../shared/data.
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
  alpha: 10.0
  beta: 0.05
  # Learn beta from this start, as VolSDF does (beta = |b| + beta_min); the course keeps it fixed.
  learn_beta: false
  beta_min: 1.0e-4

sampler:
  type: stratified
  n_pts_per_ray: 128
  min_depth: 2.0
  max_depth: 6.0
  n_importance: 0
  # The toolkit's step: only samples whose density matters go on the tape (false: all 128, as the course).
  skip_empty: true
  skip_below: 1.0e-3
  skip_behind: 1.0e-3
  occupancy_interval: 16

training:
  num_epochs: 250
  batch_size: 1024
  lr: 0.0005
  lr_scheduler_step_size: 50
  lr_scheduler_gamma: 0.8
  pretrain_iters: 1000
  init:
    type: default
  render_interval: 50
  checkpoint_interval: 10
  checkpoint_every_steps: null
  checkpoint_dir: ""
  resume: false
  max_seconds: null
  eval_at_seconds: []
  eval_every_steps: null
  # A step whose eikonal term or gradient norm is health_factor times its median over the last health_window
  # steps warns (stderr, the summary's warnings); the run goes on.
  health_factor: 100.0
  health_window: 50
  inter_weight: 0.1
  eikonal_weight: 0.02
  bounds: [[-4.0, -4.0, -4.0], [4.0, 4.0, 4.0]]
  mesh_resolution: 128

implicit_function:
  type: neural_surface
  n_harmonic_functions_xyz: 6
  n_layers_distance: 6
  n_hidden_neurons_distance: 128
  append_distance: []
  n_layers_color: 2
  n_hidden_neurons_color: 128
  append_color: []
