#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "calibration/camera.h"
#include "util/yaml.h"

namespace yubi {

// A set of calibrated cameras sharing one world frame (mm, Y up), with the calibration's quality
// figures (for example reprojection_rms_px, wand_length_std_mm), as read from and written to a rig
// file:
//   format: yubi.rig/1
//   cameras:
//     - name: cam0
//       width: 1280
//       height: 1024
//       camera_matrix: [fx, fy, cx, cy]
//       dist_coeffs: [k1, k2, p1, p2, k3]
//       cam_from_world:
//         rotation_vector: [rx, ry, rz]        # or rotation_matrix: [9 values, row-major]
//         translation: [tx, ty, tz]            # mm
//       quality: {reprojection_rms_px: 0.05}   # optional, per camera
//   quality: {...}                             # optional, whole rig; a list value is text
class Rig {
 public:
  std::vector<PinholeCamera> cameras;
  std::map<std::string, double> quality;                                // whole-rig figures
  std::map<std::string, std::map<std::string, double>> camera_quality;  // per camera name
  // Whole-rig notes, lists of text in the same `quality` section (e.g. wand_reasons).
  std::map<std::string, std::vector<std::string>> quality_text;

  // Index of the camera with this name, or -1.
  int Find(const std::string& name) const;
  // The same cameras at another resolution: image sizes and focal lengths times `factor`, principal
  // points moved so pixel centres stay at integers. Distortion (in normalised coordinates) and
  // poses are unchanged. For small test images of a real rig's geometry.
  Rig Scaled(double factor) const;
  const PinholeCamera* Get(const std::string& name) const;

  // Reads a rig from a YAML node (a rig file's root, or a `rig:` map inside another file).
  // Throws InputError naming the file, line and key of what is wrong.
  static Rig FromYaml(const YamlNode& node);
  static Rig Load(const std::string& path);
  // Writes the rig file format above; the emitter form lets other files embed a rig.
  void ToYaml(YAML::Emitter& out) const;
  std::string ToYamlString() const;
  void Save(const std::string& path) const;  // throws InputError when the file cannot be written
};

}  // namespace yubi
