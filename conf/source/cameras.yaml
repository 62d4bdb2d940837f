# Live cameras (cv2.VideoCapture): camera indices, video files, image folders or stream URLs, in
# rig order. source.calibration is required (never guessed from the current folder).
#   cuetrack-track source=cameras source.devices=[0,1] source.calibration=calibration.yml
#   cuetrack-track source=cameras 'source.devices=[left.avi,right.avi]' source.calibration=calibration.yml
#   cuetrack-track source=cameras 'source.devices=[seq/left,seq/right]' source.fps=15 source.loop=true source.calibration=seq/calibration.yml
#   cuetrack-track source=cameras source.devices=[0,1] source.calibration=calibration.yml record=session1
defaults:
  - /schema/source/cameras@_here_
  - _self_
