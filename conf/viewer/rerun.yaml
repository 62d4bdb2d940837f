# The Rerun viewer (pip install -e '.[viewer]'): images with the projected particle cloud and
# the estimate, the rig, the head's 3D trajectory, the tracker's state and evidence over time.
#   cuetrack-track viewer=rerun                       # opens the viewer
#   cuetrack-track viewer=rerun viewer.save=run.rrd   # writes a recording; open it with: rerun run.rrd
defaults:
  - /schema/viewer/rerun@_here_
  - _self_
