# cuetrack-simulate: render a synthetic stereo scene with exact ground truth into a sequence folder.
#   cuetrack-simulate scenario=walk out=/tmp/walk
#   cuetrack-simulate scenario=occlusion seed=3 n_frames=60 width=320 height=240 out=small
#   cuetrack-simulate family=walk seed=10007 out=/tmp/walk_10007   # a scene family (seed draws it)
# Every key is typed by cuetrack.sim.schema.SimulateConfig (schema/simulate): typos fail at once.
defaults:
  - schema/simulate@_here_
  - scenario: walk
  - hydra: default
  - _self_

seed: 0
n_frames: null          # null: the scenario's duration x fps
fps: 15.0               # the paper's cameras ran at 15 fps
width: 640
height: 480
camera:
  focal: null           # pixels (fx = fy); null: 0.82 x width (525 at 640: 62 deg field of view)
  principal_point: null # null: image centre
  baseline: 0.2         # metres, the paper's rig
  distortion: [-0.05, 0.0, 0.0, 0.0, 0.0]
  height: 1.6           # metres above the floor
  pitch: 5.0            # degrees looking down
  right_rotation: [0.2, -0.5, 0.1]  # degrees: real rigs are never exactly parallel
  right_focal: null
noise:
  std: 2.0              # sensor noise, grey levels
  blur: 0.6             # optical blur, Gaussian sigma in pixels
  right_gain: [1.0, 1.0, 1.0]
family: null            # a scene family (walk, occlusion, ...): seed draws the whole scene
out: null               # sequence folder; null: <run dir>/sequence
overwrite: false
progress: true
