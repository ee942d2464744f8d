# Six USB/IR cameras through V4L2 (libv4l2). Calibrate them first (yubi calibrate intrinsics, then
# wand and ground) and point `rig:` at the result; the demo rig stands in until then.
format: yubi.config/1
rig: demo_rig.yaml
marker_set: markersets/two_finger.yaml
model: models/noda-table1.yaml
fps: 120
cameras:
  - {name: cam0, backend: v4l2, device: /dev/video0, format: Mono8, width: 1280, height: 1024, fps: 120, exposure_us: 500, gain_db: 0}
  - {name: cam1, backend: v4l2, device: /dev/video2, format: Mono8, width: 1280, height: 1024, fps: 120, exposure_us: 500, gain_db: 0}
  - {name: cam2, backend: v4l2, device: /dev/video4, format: Mono8, width: 1280, height: 1024, fps: 120, exposure_us: 500, gain_db: 0}
  - {name: cam3, backend: v4l2, device: /dev/video6, format: Mono8, width: 1280, height: 1024, fps: 120, exposure_us: 500, gain_db: 0}
  - {name: cam4, backend: v4l2, device: /dev/video8, format: Mono8, width: 1280, height: 1024, fps: 120, exposure_us: 500, gain_db: 0}
  - {name: cam5, backend: v4l2, device: /dev/video10, format: Mono8, width: 1280, height: 1024, fps: 120, exposure_us: 500, gain_db: 0}
# Free-running USB cameras: frame sets are grouped by arrival time.
sync: {mode: timestamp, tolerance_ms: 3, deadline_ms: 25}
detection: {threshold: 40, min_area: 2}
