# Six GigE Vision cameras through Aravis, opened by IP address (no network discovery), triggered
# together by a hardware line. Calibrate them first and point `rig:` at the result.
format: yubi.config/1
rig: demo_rig.yaml
marker_set: markersets/two_finger.yaml
model: models/noda-table1.yaml
fps: 240
cameras:
  - {name: cam0, backend: aravis, id: 192.168.10.10, format: Mono8, width: 1280, height: 1024, exposure_us: 400, gain_db: 0, trigger: hardware, trigger_line: Line0, packet_size: 1500, buffer_count: 16}
  - {name: cam1, backend: aravis, id: 192.168.10.11, format: Mono8, width: 1280, height: 1024, exposure_us: 400, gain_db: 0, trigger: hardware, trigger_line: Line0, packet_size: 1500, buffer_count: 16}
  - {name: cam2, backend: aravis, id: 192.168.10.12, format: Mono8, width: 1280, height: 1024, exposure_us: 400, gain_db: 0, trigger: hardware, trigger_line: Line0, packet_size: 1500, buffer_count: 16}
  - {name: cam3, backend: aravis, id: 192.168.10.13, format: Mono8, width: 1280, height: 1024, exposure_us: 400, gain_db: 0, trigger: hardware, trigger_line: Line0, packet_size: 1500, buffer_count: 16}
  - {name: cam4, backend: aravis, id: 192.168.10.14, format: Mono8, width: 1280, height: 1024, exposure_us: 400, gain_db: 0, trigger: hardware, trigger_line: Line0, packet_size: 1500, buffer_count: 16}
  - {name: cam5, backend: aravis, id: 192.168.10.15, format: Mono8, width: 1280, height: 1024, exposure_us: 400, gain_db: 0, trigger: hardware, trigger_line: Line0, packet_size: 1500, buffer_count: 16}
# Triggered together: frame sets by the cameras' 16-bit GigE Vision block ids.
sync: {mode: frame_id, frame_id_bits: 16, deadline_ms: 10}
