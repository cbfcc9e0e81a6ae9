# Fitting a neural SDF to the bunny point cloud (the course's part 2): `nsr --config-name points` writes
# images/part_2_input.gif (the cloud), images/part_2.gif (the learned surface), images/part_2.ply (its mesh),
# images/part_2_summary.json (losses, time, Chamfer distance against the held-out points) and checkpoints.
# The values are the course's (SPEC section 1); `points_fast` is the toolkit's faster recipe.
seed: 1
type: train_points

data:
  image_size: [256, 256]
  # Relative to data_dir; data_dir empty = $NSR_DATA, else ../shared/data.
  point_cloud_path: bunny_pointcloud.npz
  data_dir: ""
  npz_key: verts
  npz_normals_key: null
  # Train on verts[::2]; verts[1::2] is held out for the Chamfer distance.
  train_stride: 2
  train_offset: 0

renderer:
  type: sphere_tracing
  chunk_size: 8192
  near: 0.0
  far: 5.0
  max_iters: 64
  eps: 1.0e-5

training:
  num_epochs: 5000
  batch_size: 4096
  lr: 0.0001
  # The course's train_points builds an lr scheduler (x0.8 per 50 epochs) but never steps it: a constant rate.
  lr_scheduler_step_size: 50
  lr_scheduler_gamma: 1.0
  pretrain_iters: 250
  init:
    type: default
  render_interval: 1000
  checkpoint_interval: 50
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
  normal_weight: 0.0
  bounds: [[-4.0, -4.0, -4.0], [4.0, 4.0, 4.0]]
  mesh_resolution: 128
  force_tape: false

implicit_function:
  type: neural_surface
  n_harmonic_functions_xyz: 4
  n_layers_distance: 6
  n_hidden_neurons_distance: 128
  append_distance: []
  activation:
    type: relu
