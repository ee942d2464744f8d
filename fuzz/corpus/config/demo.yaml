# The demo session: six synthetic cameras of the demo rig watching a two-finger hand move freely.
# Paths are relative to this file.
format: yubi.config/1
rig: demo_rig.yaml
marker_set: markersets/two_finger.yaml
# The simulated subject's own model (hand frame), fitted from a synthetic range of motion by
# `yubi calibrate subject`; models/noda-table1.yaml is the paper's, valid only in its own lab frame.
model: subjects/default.model.yaml
fps: 120
cameras:
  - {name: cam0, backend: synthetic}
  - {name: cam1, backend: synthetic}
  - {name: cam2, backend: synthetic}
  - {name: cam3, backend: synthetic}
  - {name: cam4, backend: synthetic}
  - {name: cam5, backend: synthetic}
synthetic:
  motion: free          # grasp | index-rotation | free | static | wand | lframe
  seed: 1
  subject: subjects/default.yaml
  render:
    background: 8       # grey level of the dark background
    noise_sigma: 2.0    # sensor noise, grey levels
    marker_peak: 220    # grey level added at a marker's centre
    blur_px: 0.6        # optics blur softening the marker edge
  occlusion: true
  stray_reflections:
    static_per_camera: 2  # fixed reflections in each image
    moving: 1             # a reflective object moving through the volume
  dropped_frames: 0.0   # chance that a camera drops a frame
  wand:
    positions_mm: [0, 120, 300]
