# Live cameras (cv2.VideoCapture): camera indices, video files or stream URLs, in rig order.
#   cuetrack-track source=cameras source.devices=[0,1] source.calibration=calibration.yml
#   cuetrack-track source=cameras 'source.devices=[left.avi,right.avi]' source.realtime=false
#   cuetrack-track source=cameras source.devices=[0,1] record=session1   # keep it as a sequence
defaults:
  - /schema/source/cameras@_here_
  - _self_
