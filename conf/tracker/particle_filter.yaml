# The paper's tracker. Every key is validated against the registered schema at compose time.
#   cuetrack-track tracker.n_particles=1000 'tracker.cues=[skin,body]'
#   cuetrack-track tracker.cue_params.skin.mode=centre
#   cuetrack-track 'tracker.refine_cues=[]'      # without the head-outline refinement
defaults:
  - /schema/tracker/particle_filter@_here_
  - _self_
n_particles: 400
resample_below: 0.25
cues: [skin, body, stereo]
# The head's outline, weighed after the cues in annealed layers (measured:
# docs/explanation/measured-defaults.md, section 9).
refine_cues: [outline]
