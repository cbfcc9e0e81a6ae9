# A scene written by hand: every shape is a primitive at the origin, then scaled, rotated (XYZ Euler
# degrees) and moved. `nsr --config-name snowman` writes images/snowman.gif.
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
  shading: lambert

output:
  name: snowman

implicit_function:
  type: sdf_surface
  sdf:
    type: scene
    shapes:
      - shape: {type: sphere, radius: 0.7}
        translation: [0.0, 0.0, -0.6]
        color: [0.95, 0.95, 0.95]
      - shape: {type: sphere, radius: 0.5}
        translation: [0.0, 0.0, 0.45]
        color: [0.95, 0.95, 0.95]
      - shape: {type: sphere, radius: 0.35}
        translation: [0.0, 0.0, 1.15]
        color: [0.95, 0.95, 0.95]
      - shape: {type: cone, height: 0.4, bottom_radius: 0.07, top_radius: 0.0}
        rotation_deg: [90.0, 0.0, 0.0]
        translation: [0.0, 0.5, 1.15]
        color: [1.0, 0.45, 0.0]
      - shape: {type: capped_cylinder, radius: 0.3, height: 0.5}
        translation: [0.0, 0.0, 1.6]
        color: [0.1, 0.1, 0.1]
      - shape: {type: torus, radii: [0.38, 0.06]}
        translation: [0.0, 0.0, 0.8]
        color: [0.8, 0.1, 0.1]
      - shape: {type: box, side_lengths: [3.0, 3.0, 0.1]}
        translation: [0.0, 0.0, -1.3]
        color: [0.3, 0.5, 0.9]
  feature:
    rainbow: false
