# Node b of the demo split over two nodes (demo_nodes.yaml): cameras cam3 cam4 cam5 of the demo rig.
# Same rig and synthetic world as demo.yaml. Run: build/bin/yubi node --config configs/demo_node_b.yaml
format: yubi.config/1
rig: demo_rig.yaml
fps: 120
cameras:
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
server:
  pub: "tcp://127.0.0.1:7731"
  ctl: "tcp://127.0.0.1:7733"  # the session's control requests for this node's cameras
