# The demo (demo.yaml) split over two camera nodes on this computer: run each node, then the session.
#   build/bin/yubi node --config configs/demo_node_a.yaml
#   build/bin/yubi node --config configs/demo_node_b.yaml
#   build/bin/yubi serve --config configs/demo_nodes.yaml
# The nodes' frame sets are put together by frame id (their synthetic cameras are triggered together
# by the shared clock). Nodes on other computers need CURVE keys: docs/nodes.md.
format: yubi.config/1
rig: demo_rig.yaml
marker_set: markersets/two_finger.yaml
model: subjects/default.model.yaml
fps: 120
nodes:
  - {name: demo_node_a, endpoint: "tcp://127.0.0.1:7730", control: "tcp://127.0.0.1:7732"}
  - {name: demo_node_b, endpoint: "tcp://127.0.0.1:7731", control: "tcp://127.0.0.1:7733"}
