# The paper's tracker. Every key is validated against the registered schema at compose time;
# the defaults are the schema's (cuetrack.filtering.settings), this file holds only what differs.
#   cuetrack-track tracker.n_particles=1000 'tracker.cues=[skin,body]'
#   cuetrack-track tracker.cue_params.skin.mode=centre
#   cuetrack-track 'tracker.refine.cues=[]'      # without the head-outline refinement
#   cuetrack-track tracker.loss.time_s=3.0 tracker.reacquire.enabled=false
defaults:
  - /schema/tracker/particle_filter@_here_
  - _self_
