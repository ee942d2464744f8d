#pragma once

#include <string>
#include <vector>

#include "calibration/rig.h"
#include "capture/camera.h"
#include "capture/frame_sync.h"
#include "sim/synthetic_camera.h"
#include "sim/world.h"
#include "tracking/blob_detector.h"
#include "tracking/reconstruction.h"
#include "util/yaml.h"

namespace yubi {

// One camera of a session config: which rig camera it is and where its frames come from.
struct CameraConfig {
  std::string name;     // a camera of the rig
  std::string backend;  // synthetic | playback | v4l2 | aravis
  std::string device;   // v4l2: /dev/videoN
  std::string id;       // aravis: IP address (GigE), serial or device id (USB3), Fake
  CameraSettings settings;
  SyntheticFaults faults;  // synthetic: injected faults
  std::string mask;        // optional PNG of regions to ignore (static reflections)
};

// The live service's network side.
struct ServerConfig {
  std::string pub = "tcp://127.0.0.1:7720";
  std::string ctl = "tcp://127.0.0.1:7721";
  bool ctl_given =
      false;  // the config names `ctl` (a camera node binds a control endpoint only then)
  std::string curve_secret_key;                // Z85 (40 chars); empty: no CURVE
  std::vector<std::string> curve_client_keys;  // Z85 public keys allowed to connect
  double status_interval_s = 1.0;
};

// A camera node (`yubi node`, docs/nodes.md) whose cameras' 2-D observations a session reads.
struct NodeConfig {
  std::string name;
  std::string endpoint;          // the node's PUB (its `yubi node --pub`)
  std::string curve_server_key;  // the node's CURVE public key (Z85); needed beyond loopback
  std::string control;           // the node's control endpoint (its config's server.ctl); "": none
};

// A session config (configs/demo.yaml):
//   format: yubi.config/1
//   rig: demo_rig.yaml                      # relative to this file
//   marker_set: markersets/two_finger.yaml
//   model: models/noda-table1.yaml
//   fps: 120
//   cameras: [{name: cam0, backend: synthetic}, ...]
//   nodes: [{name: left, endpoint: tcp://10.0.0.2:7730, curve_server_key: ...}, ...]
//   synthetic: {motion: free, seed: 1, ...}  # see SimOptions
//   detection: {...}  reconstruction: {...}  sync: {...}  server: {...}
struct Config {
  std::string path;
  Rig rig;
  std::string rig_path;
  std::string marker_set_path;
  std::string marker_set_name;
  std::string model_path;
  double fps = 120;
  std::vector<CameraConfig> cameras;  // this computer's (none when only nodes are listed)
  std::vector<NodeConfig> nodes;      // camera nodes whose cameras are the rig's others
  SimOptions synthetic;
  bool synthetic_paced = true;
  int synthetic_prerender = 0;
  BlobDetectorOptions detection;
  ReconstructionOptions reconstruction;
  FrameSyncOptions sync;
  bool sync_set = false;  // the config chose the sync mode (else: by backend)
  ServerConfig server;

  // Loads and validates; throws InputError naming file, line and key of the first problem.
  static Config Load(const std::string& path);
  // The rig restricted to the configured cameras, in config order.
  Rig CameraRig() const;
  bool AllBackends(const std::string& backend) const;
};

// True when an endpoint is reachable from other machines (not loopback, ipc or inproc): such a
// bind needs CURVE keys.
bool NeedsCurve(const ServerConfig& s);
bool IsLoopbackEndpoint(const std::string& endpoint);

}  // namespace yubi
