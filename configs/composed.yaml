# Sphere tracing a unit sphere: `nsr --config-name torus` writes images/part_1.gif.
seed: 1
type: render

data:
  image_size: [256, 256]

renderer:
  type: sphere_tracing
  chunk_size: 8192
  near: 0.0
  far: 5.0
  max_iters: 64

implicit_function:
  type: sdf_surface
  sdf:
    type: sphere
    center:
      val: [0.0, 0.0, 0.0]
      opt: false
    radius:
      val: 1.0
      opt: false
  feature:
    rainbow: true
    val: [1.0, 1.0, 1.0]
    opt: false
