# The walk of `walk`, closer to the cameras (1.5-2.3 m), while the right camera fails three times:
# black images (2.0-3.2 s), a frozen image (4.5-5.7 s) and no images at all (7.0-8.2 s).
name: camera_fault
description: the right camera goes black, freezes and drops out for 1.2 s each during a walk
duration: 10.0
jitter: 0.03
person:
  keyframes:
    - {t: 0.0, x: 0.0, y: 1.65, z: 1.9}
    - {t: 1.0, x: 0.0, y: 1.65, z: 1.9}
    - {t: 2.5, x: -0.35, y: 1.66, z: 1.6, yaw: -30}
    - {t: 4.0, x: -0.2, y: 1.64, z: 2.2, yaw: 15}
    - {t: 5.5, x: 0.3, y: 1.65, z: 2.3, yaw: 30}
    - {t: 7.0, x: 0.35, y: 1.66, z: 1.7, yaw: -10}
    - {t: 8.5, x: -0.1, y: 1.65, z: 1.5}
    - {t: 10.0, x: 0.0, y: 1.65, z: 1.9}
faults:
  - {camera: 1, kind: black, t0: 2.0, t1: 3.2}
  - {camera: 1, kind: frozen, t0: 4.5, t1: 5.7}
  - {camera: 1, kind: missing, t0: 7.0, t1: 8.2}
