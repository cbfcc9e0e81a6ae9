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
  max_iters: 64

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
