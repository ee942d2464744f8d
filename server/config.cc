#include "server/config.h"

#include <filesystem>
#include <set>

namespace yubi {

Config Config::Load(const std::string& path) {
  const YamlNode root = YamlNode::LoadFile(path);
  root.CheckKeys({"format", "rig", "marker_set", "model", "fps", "cameras", "synthetic"});
  if (root.Has("format") && root["format"].AsString() != "yubi.config/1")
    root["format"].Fail("unsupported config format '" + root["format"].AsString() +
                        "' (expected yubi.config/1)");
  Config c;
  c.path = path;
  c.rig_path = root.ResolvePath(root["rig"].AsString());
  try {
    c.rig = Rig::Load(c.rig_path);
  } catch (const InputError& e) {
    root["rig"].Fail(std::string("cannot load the rig: ") + e.what());
  }
  if (root.Has("marker_set")) {
    c.marker_set_path = root.ResolvePath(root["marker_set"].AsString());
    if (!std::filesystem::exists(c.marker_set_path))
      root["marker_set"].Fail("no such file: " + c.marker_set_path);
    c.marker_set_name = std::filesystem::path(c.marker_set_path).stem().string();
  }
  if (root.Has("model")) {
    c.model_path = root.ResolvePath(root["model"].AsString());
    if (!std::filesystem::exists(c.model_path)) root["model"].Fail("no such file: " + c.model_path);
  }
  c.fps = root.Get("fps", 120.0, 1.0, 10000.0);
  if (root.Has("cameras")) {
    const YamlNode cams = root["cameras"];
    cams.RequireSequence();
    if (cams.size() == 0) cams.Fail("at least one camera is needed");
    std::set<std::string> seen;
    for (size_t i = 0; i < cams.size(); ++i) {
      const YamlNode n = cams[i];
      n.CheckKeys({"name", "backend"});
      CameraConfig cc;
      cc.name = n["name"].AsString();
      if (c.rig.Find(cc.name) < 0) n["name"].Fail("the rig has no camera '" + cc.name + "'");
      if (!seen.insert(cc.name).second) n["name"].Fail("camera '" + cc.name + "' is configured twice");
      cc.backend = n.Get("backend", std::string("synthetic"));
      if (cc.backend != "synthetic")
        n["backend"].Fail("unknown backend '" + cc.backend + "' (expected synthetic)");
      c.cameras.push_back(cc);
    }
  } else {
    for (const PinholeCamera& cam : c.rig.cameras) c.cameras.push_back({cam.name, "synthetic"});
  }
  if (root.Has("synthetic")) c.synthetic = SimOptions::FromYaml(root["synthetic"]);
  return c;
}

Rig Config::CameraRig() const {
  Rig out;
  out.quality = rig.quality;
  for (const auto& cc : cameras) out.cameras.push_back(*rig.Get(cc.name));
  return out;
}

}  // namespace yubi
