#include "server/config.h"

#include <filesystem>
#include <set>

namespace yubi {
namespace {

void ReadSettings(const YamlNode& n, CameraSettings* s) {
  s->width = static_cast<int>(n.GetInt("width", s->width, 0, 65536));
  s->height = static_cast<int>(n.GetInt("height", s->height, 0, 65536));
  s->offset_x = static_cast<int>(n.GetInt("offset_x", s->offset_x, 0, 65536));
  s->offset_y = static_cast<int>(n.GetInt("offset_y", s->offset_y, 0, 65536));
  if (n.Has("format")) {
    const std::string f = n["format"].AsString();
    if (!ParsePixelFormat(f, &s->format))
      n["format"].Fail("unknown pixel format '" + f + "' (expected Mono8, Mono16, YUYV or MJPEG)");
  }
  s->fps = n.Get("fps", s->fps, 0, 10000);
  s->exposure_us = n.Get("exposure_us", s->exposure_us, 0, 10e6);
  s->gain_db = n.Get("gain_db", s->gain_db, -1, 100);
  if (n.Has("trigger")) {
    const std::string t = n["trigger"].AsString();
    if (t == "free-run")
      s->trigger = TriggerMode::kFreeRun;
    else if (t == "software")
      s->trigger = TriggerMode::kSoftware;
    else if (t == "hardware")
      s->trigger = TriggerMode::kHardware;
    else
      n["trigger"].Fail("unknown trigger '" + t + "' (expected free-run, software or hardware)");
  }
  s->trigger_line = n.Get("trigger_line", s->trigger_line);
  s->packet_size = static_cast<int>(n.GetInt("packet_size", s->packet_size, 0, 65535));
  s->buffer_count = static_cast<int>(n.GetInt("buffer_count", s->buffer_count, 2, 256));
  s->mono16_shift = static_cast<int>(n.GetInt("mono16_shift", s->mono16_shift, 0, 15));
}

void ReadDetection(const YamlNode& n, BlobDetectorOptions* d) {
  n.CheckKeys({"threshold", "min_step", "noise_k", "min_contrast", "contrast_k", "weight_k",
               "min_area", "max_area", "min_roundness", "merged_roundness", "max_blobs", "margin",
               "split_merged"});
  // threshold: auto (follows the image's background and noise) or a fixed grey level.
  if (n.Has("threshold")) {
    const YamlNode t = n["threshold"];
    const std::string err =
        t.IsScalar() ? d->SetThreshold(t.AsString()) : "is neither auto nor a grey level 0-254";
    if (!err.empty()) t.Fail(err);
  }
  d->min_step = static_cast<int>(n.GetInt("min_step", d->min_step, 1, 254));
  d->noise_k = static_cast<float>(n.Get("noise_k", d->noise_k, 0, 100));
  d->min_contrast = static_cast<int>(n.GetInt("min_contrast", d->min_contrast, 0, 255));
  d->contrast_k = static_cast<float>(n.Get("contrast_k", d->contrast_k, 0, 100));
  d->weight_k = static_cast<float>(n.Get("weight_k", d->weight_k, 0, 20));
  d->min_area = static_cast<float>(n.Get("min_area", d->min_area, 0, 1e6));
  d->max_area = static_cast<float>(n.Get("max_area", d->max_area, 0, 1e7));
  d->min_roundness = static_cast<float>(n.Get("min_roundness", d->min_roundness, 0, 1));
  d->merged_roundness = static_cast<float>(n.Get("merged_roundness", d->merged_roundness, 0, 1));
  d->max_blobs = static_cast<int>(n.GetInt("max_blobs", d->max_blobs, 1, 100000));
  d->margin = static_cast<int>(n.GetInt("margin", d->margin, 0, 16));
  d->split_merged = n.GetBool("split_merged", d->split_merged);
  const std::string err = d->Check();
  if (!err.empty()) n.Fail(err);
}

void ReadReconstruction(const YamlNode& n, ReconstructionOptions* r) {
  n.CheckKeys({"epipolar_px", "reproj_px", "split_reproj_px", "two_view_epipolar_px",
               "two_view_near_mm", "min_angle_deg", "volume_min", "volume_max", "allow_two_view",
               "static_frames", "min_separation_mm", "explained_px"});
  r->epipolar_px = n.Get("epipolar_px", r->epipolar_px, 0.01, 100);
  r->reproj_px = n.Get("reproj_px", r->reproj_px, 0.01, 100);
  r->split_reproj_px = n.Get("split_reproj_px", r->split_reproj_px, 0.01, 100);
  r->two_view_epipolar_px = n.Get("two_view_epipolar_px", r->two_view_epipolar_px, 0.01, 100);
  r->two_view_near_mm = n.Get("two_view_near_mm", r->two_view_near_mm, 0, 1e6);
  r->min_angle_deg = n.Get("min_angle_deg", r->min_angle_deg, 0, 90);
  if (n.Has("volume_min")) {
    const auto v = n["volume_min"].AsDoubles(3);
    r->volume_min = {v[0], v[1], v[2]};
  }
  if (n.Has("volume_max")) {
    const auto v = n["volume_max"].AsDoubles(3);
    r->volume_max = {v[0], v[1], v[2]};
  }
  r->allow_two_view = n.GetBool("allow_two_view", r->allow_two_view);
  r->static_frames = static_cast<int>(n.GetInt("static_frames", r->static_frames, 0, 1000000));
  r->min_separation_mm = n.Get("min_separation_mm", r->min_separation_mm, 0, 1000);
  r->explained_px = n.Get("explained_px", r->explained_px, 0, 100);
  if (const std::string p = r->Check(); !p.empty()) n.Fail(p);
}

void ReadSync(const YamlNode& n, double fps, FrameSyncOptions* s) {
  n.CheckKeys({"mode", "frame_id_bits", "tolerance_ms", "deadline_ms", "absent_after_ms",
               "device_timestamps", "match_px"});
  if (n.Has("mode")) {
    const std::string m = n["mode"].AsString();
    if (m == "frame_id") {
      s->mode = FrameSyncOptions::Mode::kFrameId;
    } else if (m == "timestamp") {
      s->mode = FrameSyncOptions::Mode::kTimestamp;
    } else if (m == "interpolate") {
      s->mode = FrameSyncOptions::Mode::kTimestamp;
      s->interpolate = true;
      // Free-running cameras are up to half a frame apart from the nearest frame of any other.
      s->tolerance_ns = static_cast<int64_t>(0.75e9 / fps);
    } else {
      n["mode"].Fail("unknown sync mode '" + m + "' (expected frame_id, timestamp or interpolate)");
    }
  }
  if (n.Has("match_px") && !s->interpolate)
    n["match_px"].Fail("only the interpolate mode matches blobs between frames");
  s->interpolate_match_px = n.Get("match_px", s->interpolate_match_px, 0.5, 1000);
  s->frame_id_bits = static_cast<int>(n.GetInt("frame_id_bits", s->frame_id_bits, 8, 64));
  s->tolerance_ns =
      static_cast<int64_t>(n.Get("tolerance_ms", s->tolerance_ns / 1e6, 0, 1e4) * 1e6);
  if (s->interpolate && s->tolerance_ns * fps >= 1e9)
    n["tolerance_ms"].Fail("a frame set must span less than one frame period (" +
                           std::to_string(1e3 / fps) + " ms) to hold one frame of each camera");
  s->deadline_ns = static_cast<int64_t>(n.Get("deadline_ms", s->deadline_ns / 1e6, 0, 1e4) * 1e6);
  s->absent_after_ns =
      static_cast<int64_t>(n.Get("absent_after_ms", s->absent_after_ns / 1e6, 0, 1e6) * 1e6);
  s->use_device_timestamps = n.GetBool("device_timestamps", s->use_device_timestamps);
  if (const std::string p = s->Check(); !p.empty()) n.Fail(p);
}

bool IsLoopback(const std::string& endpoint) {
  return endpoint.rfind("tcp://127.", 0) == 0 || endpoint.rfind("tcp://localhost:", 0) == 0 ||
         endpoint.rfind("tcp://[::1]:", 0) == 0 || endpoint.rfind("ipc://", 0) == 0 ||
         endpoint.rfind("inproc://", 0) == 0;
}

void ReadServer(const YamlNode& n, ServerConfig* s) {
  n.CheckKeys({"pub", "ctl", "curve_secret_key", "curve_client_keys", "status_interval_s"});
  s->pub = n.Get("pub", s->pub);
  s->ctl = n.Get("ctl", s->ctl);
  s->ctl_given = n.Has("ctl");
  if (s->pub == s->ctl) n["ctl"].Fail("the control endpoint must differ from the stream endpoint");
  s->curve_secret_key = n.Get("curve_secret_key", std::string());
  if (!s->curve_secret_key.empty() && s->curve_secret_key.size() != 40)
    n["curve_secret_key"].Fail("a CURVE key is 40 Z85 characters");
  if (n.Has("curve_client_keys")) {
    const YamlNode keys = n["curve_client_keys"];
    keys.RequireSequence();
    for (size_t i = 0; i < keys.size(); ++i) {
      const std::string k = keys[i].AsString();
      if (k.size() != 40) keys[i].Fail("a CURVE key is 40 Z85 characters");
      s->curve_client_keys.push_back(k);
    }
  }
  s->status_interval_s = n.Get("status_interval_s", s->status_interval_s, 0.05, 3600);
}

void ReadNodes(const YamlNode& nodes, Config* c) {
  nodes.RequireSequence();
  if (nodes.size() == 0) nodes.Fail("at least one node is needed (or leave nodes out)");
  std::set<std::string> names, endpoints;
  for (size_t i = 0; i < nodes.size(); ++i) {
    const YamlNode n = nodes[i];
    n.CheckKeys({"name", "endpoint", "curve_server_key", "control"});
    NodeConfig nc;
    nc.name = n["name"].AsString();
    if (nc.name.empty()) n["name"].Fail("a node needs a name");
    if (!names.insert(nc.name).second) n["name"].Fail("node '" + nc.name + "' is listed twice");
    nc.endpoint = n["endpoint"].AsString();
    if (nc.endpoint.rfind("tcp://", 0) != 0 && nc.endpoint.rfind("ipc://", 0) != 0)
      n["endpoint"].Fail("a node endpoint is tcp://HOST:PORT or ipc://PATH");
    if (!endpoints.insert(nc.endpoint).second)
      n["endpoint"].Fail("endpoint '" + nc.endpoint + "' is listed for two nodes");
    nc.curve_server_key = n.Get("curve_server_key", std::string());
    if (!nc.curve_server_key.empty() && nc.curve_server_key.size() != 40)
      n["curve_server_key"].Fail("a CURVE key is 40 Z85 characters");
    if (!IsLoopback(nc.endpoint) && nc.curve_server_key.empty())
      n["endpoint"].Fail("node '" + nc.name + "' is beyond loopback: give its curve_server_key " +
                         "(the node's public key) and server.curve_secret_key");
    nc.control = n.Get("control", std::string());
    if (!nc.control.empty()) {
      if (nc.control.rfind("tcp://", 0) != 0 && nc.control.rfind("ipc://", 0) != 0)
        n["control"].Fail("a node's control endpoint is tcp://HOST:PORT or ipc://PATH");
      if (nc.control == nc.endpoint)
        n["control"].Fail("the node's control endpoint must differ from its endpoint");
      // One endpoint, one node and one purpose: requests for one node must not reach another.
      if (!endpoints.insert(nc.control).second)
        n["control"].Fail("endpoint '" + nc.control + "' is listed for two nodes");
      if (!IsLoopback(nc.control) && nc.curve_server_key.empty())
        n["control"].Fail("node '" + nc.name + "' is controlled beyond loopback: give its " +
                          "curve_server_key (the node's public key)");
    }
    c->nodes.push_back(nc);
  }
}

}  // namespace

bool IsLoopbackEndpoint(const std::string& endpoint) { return IsLoopback(endpoint); }

bool NeedsCurve(const ServerConfig& s) { return !IsLoopback(s.pub) || !IsLoopback(s.ctl); }

Config Config::Load(const std::string& path) {
  const YamlNode root = YamlNode::LoadFile(path);
  root.CheckKeys({"format", "rig", "marker_set", "model", "fps", "cameras", "nodes", "synthetic",
                  "detection", "reconstruction", "sync", "server"});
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
    std::set<std::string> seen, devices;
    for (size_t i = 0; i < cams.size(); ++i) {
      const YamlNode n = cams[i];
      n.CheckKeys({"name", "backend", "device", "id", "width", "height", "offset_x", "offset_y",
                   "format", "fps", "exposure_us", "gain_db", "trigger", "trigger_line",
                   "packet_size", "buffer_count", "mono16_shift", "faults", "mask"});
      CameraConfig cc;
      cc.name = n["name"].AsString();
      if (c.rig.Find(cc.name) < 0) n["name"].Fail("the rig has no camera '" + cc.name + "'");
      if (!seen.insert(cc.name).second)
        n["name"].Fail("camera '" + cc.name + "' is configured twice");
      cc.backend = n.Get("backend", std::string("synthetic"));
      if (cc.backend == "v4l2") {
        cc.device = n["device"].AsString();
        if (!devices.insert("v4l2:" + cc.device).second)
          n["device"].Fail("device '" + cc.device + "' is used by two cameras");
      } else if (cc.backend == "aravis") {
        cc.id = n["id"].AsString();
        if (!devices.insert("aravis:" + cc.id).second)
          n["id"].Fail("camera id '" + cc.id + "' is used by two cameras");
      } else if (cc.backend != "synthetic" && cc.backend != "playback") {
        n["backend"].Fail("unknown backend '" + cc.backend +
                          "' (expected synthetic, playback, v4l2 or aravis)");
      }
      if (cc.backend != "v4l2" && n.Has("device"))
        n["device"].Fail("only v4l2 cameras have a device");
      if (cc.backend != "aravis" && n.Has("id")) n["id"].Fail("only aravis cameras have an id");
      ReadSettings(n, &cc.settings);
      if (n.Has("faults")) {
        if (cc.backend != "synthetic") n["faults"].Fail("only synthetic cameras take faults");
        const YamlNode f = n["faults"];
        f.CheckKeys({"unplug_at_s", "unplug_for_s", "stall_at_s", "stall_for_s", "repeat_every_s"});
        cc.faults.unplug_at_s = f.Get("unplug_at_s", -1.0, -1, 1e6);
        cc.faults.unplug_for_s = f.Get("unplug_for_s", 0.0, 0, 1e6);
        cc.faults.stall_at_s = f.Get("stall_at_s", -1.0, -1, 1e6);
        cc.faults.stall_for_s = f.Get("stall_for_s", 0.0, 0, 1e6);
        cc.faults.repeat_every_s = f.Get("repeat_every_s", 0.0, 0, 1e6);
        const double every = cc.faults.repeat_every_s;
        if (every > 0 && (cc.faults.unplug_at_s + cc.faults.unplug_for_s >= every ||
                          cc.faults.stall_at_s + cc.faults.stall_for_s >= every))
          f["repeat_every_s"].Fail("a repeated fault must end within its period (at_s + for_s < " +
                                   std::to_string(every) + ")");
      }
      if (n.Has("mask")) {
        cc.mask = n.ResolvePath(n["mask"].AsString());
        if (!std::filesystem::exists(cc.mask)) n["mask"].Fail("no such file: " + cc.mask);
      }
      c.cameras.push_back(cc);
    }
  } else if (!root.Has("nodes")) {
    for (const PinholeCamera& cam : c.rig.cameras) {
      CameraConfig cc;
      cc.name = cam.name;
      cc.backend = "synthetic";
      c.cameras.push_back(cc);
    }
  }
  if (root.Has("nodes")) ReadNodes(root["nodes"], &c);
  if (root.Has("synthetic")) {
    const YamlNode s = root["synthetic"];
    // How the synthetic cameras deliver is read here; the world itself by SimOptions.
    if (s.Has("paced")) c.synthetic_paced = s["paced"].AsBool();
    if (s.Has("prerender"))
      c.synthetic_prerender = static_cast<int>(s["prerender"].AsInt(0, 100000));
    c.synthetic = SimOptions::FromYaml(s);
  }
  if (root.Has("detection")) ReadDetection(root["detection"], &c.detection);
  if (root.Has("reconstruction")) ReadReconstruction(root["reconstruction"], &c.reconstruction);
  if (root.Has("sync")) {
    ReadSync(root["sync"], c.fps, &c.sync);
    c.sync_set = true;
  }
  if (root.Has("server")) ReadServer(root["server"], &c.server);
  for (size_t i = 0; i < c.nodes.size(); ++i)
    if (!c.nodes[i].curve_server_key.empty() && c.server.curve_secret_key.empty())
      root["nodes"][i]["curve_server_key"].Fail(
          "a CURVE node needs the session's own key too (server.curve_secret_key)");
  return c;
}

Rig Config::CameraRig() const {
  Rig out;
  out.quality = rig.quality;
  for (const auto& cc : cameras) out.cameras.push_back(*rig.Get(cc.name));
  return out;
}

bool Config::AllBackends(const std::string& backend) const {
  for (const auto& c : cameras)
    if (c.backend != backend) return false;
  return true;
}

}  // namespace yubi
