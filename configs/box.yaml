# Sphere tracing a box: `nsr --config-name box` writes images/box.gif.
seed: 1
type: render

data:
  image_size: [256, 256]

renderer:
  type: sphere_tracing
  chunk_size: 8192
  near: 0.0
  far: 5.0
  # SPEC's course configs trace 64 steps; rays that converge stop early, so a larger cap costs only the few that
  # creep along a silhouette or between shapes, and 512 is on the accuracy-against-time fronts of `nsr front
  # trace` (docs/studies.md) where 64 is not: as fast to within 5%, with 100-5000x less depth error.
  max_iters: 512
  eps: 1.0e-5

output:
  name: box

implicit_function:
  type: sdf_surface
  sdf:
    type: box
    center:
      val: [0.0, 0.0, 0.0]
      opt: false
    side_lengths:
      val: [1.75, 1.75, 1.75]
      opt: false
  feature:
    rainbow: true
    val: [1.0, 1.0, 1.0]
    opt: false
