# The demo with the paper's reduced marker set: the simulated subject wears only the fingertips (J1,
# J9) and the back of the hand (J4, J5, J6); the finger joints J2, J3, J7, J8 come from the
# subject's model every frame (its positions-only part, fitted with the full set). Paths are
# relative to this file. The subject wears its own reduced set: its fingertips' workspaces, learnt
# with the model, keep the labels on the fingertips.
format: yubi.config/1
rig: demo_rig.yaml
marker_set: subjects/default.reduced.yaml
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
  markers_worn: [J1, J4, J5, J6, J9]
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
