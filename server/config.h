#pragma once

#include <string>
#include <vector>

#include "calibration/rig.h"
#include "sim/world.h"
#include "util/yaml.h"

namespace yubi {

// One camera of a session config: which rig camera it is and where its frames come from.
struct CameraConfig {
  std::string name;     // a camera of the rig
  std::string backend;  // synthetic (more backends come with acquisition)
};

// A session config (configs/demo.yaml):
//   format: yubi.config/1
//   rig: demo_rig.yaml                      # relative to this file
//   marker_set: markersets/two_finger.yaml
//   fps: 120
//   cameras: [{name: cam0, backend: synthetic}, ...]
//   synthetic: {motion: free, seed: 1, ...}  # see SimOptions
struct Config {
  std::string path;
  Rig rig;
  std::string rig_path;
  std::string marker_set_path;
  std::string marker_set_name;
  std::string model_path;
  double fps = 120;
  std::vector<CameraConfig> cameras;
  SimOptions synthetic;

  // Loads and validates; throws InputError naming file, line and key of the first problem.
  static Config Load(const std::string& path);
  // The rig restricted to the configured cameras, in config order.
  Rig CameraRig() const;
};

}  // namespace yubi
