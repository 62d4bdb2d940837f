# cuetrack-simulate: render a synthetic stereo scene with exact ground truth into a sequence folder.
#   cuetrack-simulate scenario=walk out=/tmp/walk
#   cuetrack-simulate scenario=occlusion scene_seed=3 n_frames=60 width=320 height=240 out=small
#   cuetrack-simulate family=walk scene_seed=10007 out=/tmp/walk_10007   # a scene family (its seed draws it)
# Every key is typed by cuetrack.sim.schema.SimulateConfig (schema/simulate): typos fail at once.
# Its defaults (640x480 at the paper's 15 fps, its 20 cm baseline) live there, not here.
defaults:
  - schema/simulate@_here_
  - scenario: walk
  - hydra: default
  - _self_
