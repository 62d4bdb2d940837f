# cuetrack-track: track one sequence and write tracks.csv.
#   cuetrack-track                                  # the built-in default scene (rendered once, cached)
#   cuetrack-track scenario=occlusion               # another simulator scenario (conf/scenario)
#   cuetrack-track sequence=PATH tracker=triangulation_kalman output=tracks.csv
#   cuetrack-track source=cameras source.devices=[0,1] source.calibration=FILE record=DIR   # live (conf/source/cameras.yaml)
#   cuetrack-track viewer=rerun viewer.save=run.rrd  # a Rerun recording of the run (conf/viewer/rerun.yaml)
defaults:
  - schema/track@_here_
  - tracker: particle_filter
  - source: sequence
  - scenario: walk
  - viewer: none
  - hydra: default
  - _self_
