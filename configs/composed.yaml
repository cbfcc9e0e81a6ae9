# A composed scene: the pyramid of 55 touching spheres (5x5 + 4x4 + 3x3 + 2x2 + 1), one colour per level,
# through the BVH. `nsr --config-name composed` writes images/composed.gif.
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
  shading: lambert

output:
  name: composed

implicit_function:
  type: sdf_surface
  sdf:
    type: pyramid
    levels: 5
    radius: 0.3
  feature:
    rainbow: false
