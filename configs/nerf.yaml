# The NeRF baseline on the same data (for the fewer-views comparison, the course's extra 4.2), as the course's NeRF
# assignment configured it: harmonic 6 frequencies for the point, 2 for the view direction; 6 x 128 ReLU layers
# with the encoding appended at layer 3; a ReLU density head; a colour head of 1 x 64 on the feature and the
# direction's encoding, sigmoid; 128 stratified samples in [2, 6]. Writes images/part_3.gif and the summary.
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
  type: volume
  chunk_size: 32768
  white_background: false

sampler:
  type: stratified
  n_pts_per_ray: 128
  min_depth: 2.0
  max_depth: 6.0

training:
  num_epochs: 250
  batch_size: 1024
  lr: 0.0005
  lr_scheduler_step_size: 50
  lr_scheduler_gamma: 0.8
  pretrain_iters: 0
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
  inter_weight: 0.0
  eikonal_weight: 0.0
  bounds: [[-4.0, -4.0, -4.0], [4.0, 4.0, 4.0]]

implicit_function:
  type: nerf
  n_harmonic_functions_xyz: 6
  n_harmonic_functions_dir: 2
  n_layers_xyz: 6
  n_hidden_neurons_xyz: 128
  append_xyz: [3]
  n_layers_color: 1
  n_hidden_neurons_dir: 64
