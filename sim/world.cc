#include "sim/world.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>

#include "util/check.h"
#include "util/error.h"

namespace yubi {
namespace {

uint64_t Mix(uint64_t x) {
  // splitmix64: a cheap, well-spread hash for per-frame random decisions.
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

uint64_t Hash3(uint64_t a, uint64_t b, uint64_t c) { return Mix(Mix(Mix(a) ^ b) ^ c); }

}  // namespace

void DrawMarkerDisc(uint8_t* img, int width, int height, int stride, const Eigen::Vector2d& uv,
                    double radius_px, double peak, double blur_px) {
  const double reach = radius_px + 3.5 * blur_px + 1.0;
  const int x0 = std::max(0, static_cast<int>(std::floor(uv.x() - reach)));
  const int x1 = std::min(width - 1, static_cast<int>(std::ceil(uv.x() + reach)));
  const int y0 = std::max(0, static_cast<int>(std::floor(uv.y() - reach)));
  const int y1 = std::min(height - 1, static_cast<int>(std::ceil(uv.y() + reach)));
  const double inv_r2 = 1.0 / (radius_px * radius_px);
  const double inv_blur = 1.0 / (std::sqrt(2.0) * std::max(blur_px, 1e-3));
  for (int y = y0; y <= y1; ++y) {
    uint8_t* row = img + static_cast<size_t>(y) * stride;
    const double dy = y - uv.y();
    for (int x = x0; x <= x1; ++x) {
      const double dx = x - uv.x();
      const double rho2 = dx * dx + dy * dy;
      const double rho = std::sqrt(rho2);
      // A retro-reflective sphere shines back brightest at its centre; the optics blur its edge.
      const double dome = 0.8 + 0.2 * std::sqrt(std::max(0.0, 1.0 - rho2 * inv_r2));
      const double edge = 0.5 * std::erfc((rho - radius_px) * inv_blur);
      const int add = static_cast<int>(std::lround(peak * dome * edge));
      if (add <= 0) continue;
      row[x] = static_cast<uint8_t>(std::min(255, row[x] + add));
    }
  }
}

void DrawMarkerBlob(uint8_t* img, int width, int height, int stride, const Eigen::Vector2d& uv,
                    double radius_px, double peak, double blur_px, const BlobLook& look) {
  const double sa = std::sqrt(std::max(1.0, look.aspect));
  const double reach =
      radius_px * sa + 3.5 * blur_px + (look.halo > 0 ? 4 * look.halo_sigma : 0) + 1;
  const int x0 = std::max(0, static_cast<int>(std::floor(uv.x() - reach)));
  const int x1 = std::min(width - 1, static_cast<int>(std::ceil(uv.x() + reach)));
  const int y0 = std::max(0, static_cast<int>(std::floor(uv.y() - reach)));
  const int y1 = std::min(height - 1, static_cast<int>(std::ceil(uv.y() + reach)));
  const double c = std::cos(look.angle), s = std::sin(look.angle);
  const double inv_r2 = 1.0 / (radius_px * radius_px);
  const double inv_blur = 1.0 / (std::sqrt(2.0) * std::max(blur_px, 1e-3));
  const double inv_halo = 1.0 / (2.0 * look.halo_sigma * look.halo_sigma);
  for (int y = y0; y <= y1; ++y) {
    uint8_t* row = img + static_cast<size_t>(y) * stride;
    const double dy = y - uv.y();
    for (int x = x0; x <= x1; ++x) {
      const double dx = x - uv.x();
      // In the ellipse's own axes, scaled so that it becomes the disc of the same area.
      const double u = (dx * c + dy * s) / sa, v = (-dx * s + dy * c) * sa;
      const double rho2 = u * u + v * v;
      const double rho = std::sqrt(rho2);
      const double dome = 0.8 + 0.2 * std::sqrt(std::max(0.0, 1.0 - rho2 * inv_r2));
      const double edge = 0.5 * std::erfc((rho - radius_px) * inv_blur);
      const double out = std::max(0.0, rho - radius_px);
      const double halo = look.halo > 0 ? look.halo * std::exp(-out * out * inv_halo) : 0;
      const int add = static_cast<int>(std::lround(peak * (dome * edge + halo)));
      if (add <= 0) continue;
      row[x] = static_cast<uint8_t>(std::min(255, row[x] + add));
    }
  }
}

void AddSlope(uint8_t* img, int width, int height, int stride, double slope, double angle) {
  const double gx = slope * std::cos(angle), gy = slope * std::sin(angle);
  for (int y = 0; y < height; ++y) {
    uint8_t* row = img + static_cast<size_t>(y) * stride;
    const double base = gy * (y - 0.5 * (height - 1)) - gx * 0.5 * (width - 1);
    for (int x = 0; x < width; ++x) {
      const long v = row[x] + std::lround(base + gx * x);
      row[x] = static_cast<uint8_t>(std::clamp(v, 0L, 255L));
    }
  }
}

std::vector<std::string> FrameTruth::VisibleCameras(size_t m, const Rig& rig) const {
  std::vector<std::string> out;
  for (size_t c = 0; c < views.size(); ++c)
    if (!dropped[c] && views[c][m].visible) out.push_back(rig.cameras[c].name);
  return out;
}

bool SimOptions::Worn(const std::string& label) const {
  if (markers_worn.empty() || label.empty() || label[0] != 'J') return true;
  return std::find(markers_worn.begin(), markers_worn.end(), label) != markers_worn.end();
}

std::string RenderOptions::Check() const {
  return check::First(
      {check::Range("background", background, 0, 200),
       check::Range("noise_sigma", noise_sigma, 0, 50),
       check::Range("marker_peak", marker_peak, 1, 255), check::Range("blur_px", blur_px, 0.05, 5),
       check::Range("static_strays_per_camera", static_strays_per_camera, 0, 50),
       check::Range("drop_probability", drop_probability, 0, 0.5),
       check::Range("real.gain", real.gain, 0.1, 20), check::Range("real.halo", real.halo, 0, 1),
       check::Range("real.halo_sigma_px", real.halo_sigma_px, 0.1, 50),
       check::Range("real.slope", real.slope, -1, 1),
       check::Range("real.max_aspect", real.max_aspect, 1, 3)});
}

SimOptions SimOptions::FromYaml(const YamlNode& n) {
  // paced and prerender describe the synthetic cameras, not the world: the session config reads
  // them.
  n.CheckKeys({"motion", "seed", "subject", "render", "occlusion", "stray_reflections",
               "dropped_frames", "wand", "volume", "paced", "prerender", "time_offsets_ms",
               "markers_worn"});
  SimOptions o;
  if (n.Has("motion")) {
    try {
      o.motion.kind = ParseMotion(n["motion"].AsString());
    } catch (const InputError& e) {
      n["motion"].Fail(e.what());
    }
  }
  o.motion.seed = static_cast<uint64_t>(n.GetInt("seed", 1, 0, int64_t{1} << 62));
  if (n.Has("subject")) {
    const YamlNode s = n["subject"];
    if (s.IsScalar()) {
      o.motion.hand = HandParams::FromYaml(YamlNode::LoadFile(s.ResolvePath(s.AsString())));
    } else {
      o.motion.hand = HandParams::FromYaml(s);
    }
  }
  if (n.Has("render")) {
    const YamlNode r = n["render"];
    r.CheckKeys({"background", "noise_sigma", "marker_peak", "blur_px", "real_blobs"});
    o.render.background = r.Get("background", o.render.background, 0, 200);
    o.render.noise_sigma = r.Get("noise_sigma", o.render.noise_sigma, 0, 50);
    o.render.marker_peak = r.Get("marker_peak", o.render.marker_peak, 1, 255);
    o.render.blur_px = r.Get("blur_px", o.render.blur_px, 0.05, 5);
    if (r.Has("real_blobs")) {
      const YamlNode b = r["real_blobs"];
      b.CheckKeys({"gain", "halo", "halo_sigma_px", "slope", "max_aspect"});
      auto& rb = o.render.real;
      rb.on = true;
      rb.gain = b.Get("gain", rb.gain, 0.1, 20);
      rb.halo = b.Get("halo", rb.halo, 0, 1);
      rb.halo_sigma_px = b.Get("halo_sigma_px", rb.halo_sigma_px, 0.1, 50);
      rb.slope = b.Get("slope", rb.slope, -1, 1);
      rb.max_aspect = b.Get("max_aspect", rb.max_aspect, 1, 3);
    }
  }
  o.render.occlusion = n.GetBool("occlusion", true);
  if (n.Has("stray_reflections")) {
    const YamlNode s = n["stray_reflections"];
    s.CheckKeys({"static_per_camera", "moving"});
    o.render.static_strays_per_camera = static_cast<int>(s.GetInt("static_per_camera", 0, 0, 50));
    o.motion.moving_strays = static_cast<int>(s.GetInt("moving", 0, 0, 20));
  }
  o.render.drop_probability = n.Get("dropped_frames", 0.0, 0.0, 0.5);
  if (n.Has("wand")) {
    const YamlNode w = n["wand"];
    w.CheckKeys({"positions_mm"});
    const YamlNode p = w["positions_mm"];
    p.RequireSequence(3);
    o.motion.wand.positions_mm = p.AsDoubles(3);
    const auto& v = o.motion.wand.positions_mm;
    if (!(v[0] < v[1] && v[1] < v[2])) p.Fail("wand marker positions must increase");
    if (std::abs((v[1] - v[0]) - (v[2] - v[1])) < 10)
      p.Fail("wand spacing must be unequal (by at least 10 mm) so its ends can be told apart");
  }
  if (n.Has("time_offsets_ms")) {
    const YamlNode t = n["time_offsets_ms"];
    t.RequireMap();
    for (const auto& kv : t.raw()) {
      const std::string name = kv.first.as<std::string>();
      o.time_offsets_ms[name] = t[name].AsDouble(0, 1000);
    }
  }
  if (n.Has("markers_worn")) {
    const YamlNode w = n["markers_worn"];
    w.RequireSequence();
    const auto& labels = HandMarkerLabels();
    for (size_t i = 0; i < w.size(); ++i) {
      const std::string l = w[i].AsString();
      if (std::find(labels.begin(), labels.end(), l) == labels.end())
        w[i].Fail("'" + l + "' is not a hand marker (J1 to J9)");
      if (std::find(o.markers_worn.begin(), o.markers_worn.end(), l) != o.markers_worn.end())
        w[i].Fail("'" + l + "' is listed twice");
      o.markers_worn.push_back(l);
    }
    if (o.markers_worn.empty()) w.Fail("list the markers worn (or leave the key out: all nine)");
  }
  if (n.Has("volume")) {
    const YamlNode v = n["volume"];
    v.CheckKeys({"centre", "half_size"});
    if (v.Has("centre")) {
      const auto c = v["centre"].AsDoubles(3);
      o.motion.volume.centre = {c[0], c[1], c[2]};
    }
    if (v.Has("half_size")) {
      const auto h = v["half_size"].AsDoubles(3);
      for (double x : h)
        if (x <= 0) v["half_size"].Fail("sizes must be positive");
      o.motion.volume.half_size = {h[0], h[1], h[2]};
    }
  }
  return o;
}

SyntheticWorld::SyntheticWorld(Rig rig, SimOptions options, double fps)
    : rig_(std::move(rig)), options_(std::move(options)), fps_(fps) {
  if (const std::string p = options_.render.Check(); !p.empty())
    throw InputError("synthetic render: " + p);
  if (!(fps_ > 0)) throw InputError("synthetic world: " + check::Positive("fps", fps_));
  motion_ = MakeMotion(options_.motion);
  int max_w = 0, max_h = 0;
  for (const auto& c : rig_.cameras) {
    max_w = std::max(max_w, c.width);
    max_h = std::max(max_h, c.height);
  }
  bank_frame_ = static_cast<size_t>(max_w) * max_h;
  noise_bank_.resize(2 * bank_frame_ + 64);
  const RenderOptions& r = options_.render;
  if (r.noise_sigma > 0) {
    std::mt19937_64 rng(options_.motion.seed * 7919 + 3);
    std::normal_distribution<float> noise(static_cast<float>(r.background),
                                          static_cast<float>(r.noise_sigma));
    for (auto& p : noise_bank_)
      p = static_cast<uint8_t>(std::clamp(std::lround(noise(rng)), 0L, 255L));
  } else {
    std::fill(noise_bank_.begin(), noise_bank_.end(),
              static_cast<uint8_t>(std::lround(r.background)));
  }
  static_strays_.resize(rig_.cameras.size());
  for (size_t c = 0; c < rig_.cameras.size(); ++c) {
    std::mt19937_64 rng(Hash3(options_.motion.seed, 0x5157, c));
    std::uniform_real_distribution<double> ux(20, rig_.cameras[c].width - 20),
        uy(20, rig_.cameras[c].height - 20), ur(1.5, 4.5), up(100, 230);
    for (int i = 0; i < r.static_strays_per_camera; ++i)
      static_strays_[c].push_back({{ux(rng), uy(rng)}, ur(rng), up(rng)});
  }
  offset_ns_.assign(rig_.cameras.size(), 0);
  for (const auto& [name, ms] : options_.time_offsets_ms) {
    const int c = rig_.Find(name);
    if (c < 0) throw InputError("synthetic.time_offsets_ms: the rig has no camera '" + name + "'");
    if (!(ms >= 0 && ms * 1e-3 * fps_ < 1))
      throw InputError("synthetic.time_offsets_ms." + name + ": " + std::to_string(ms) +
                       " ms is not within one frame period [0, " + std::to_string(1e3 / fps_) +
                       ") ms");
    offset_ns_[c] = std::llround(ms * 1e6);
    any_offset_ = any_offset_ || offset_ns_[c] != 0;
  }
}

int64_t SyntheticWorld::CameraTimeNs(int cam, int64_t frame) const {
  return static_cast<int64_t>(std::llround(frame * 1e9 / fps_)) + offset_ns_[cam];
}

FrameTruth SyntheticWorld::Truth(int64_t frame, int only_camera) const {
  FrameTruth t = TruthOf(frame, motion_->At(frame / fps_), only_camera);
  if (!any_offset_) return t;
  // Each offset camera sees the motion where it is at that camera's exposure.
  for (size_t c = 0; c < rig_.cameras.size(); ++c) {
    if (offset_ns_[c] == 0 || (only_camera >= 0 && static_cast<size_t>(only_camera) != c)) continue;
    const Scene at = motion_->At(t.camera_timestamp_ns[c] * 1e-9);
    std::vector<MarkerView> views;
    ComputeViews(c, at, &views);
    // Views are per marker of the frame's scene: carry them over by label.
    for (size_t m = 0; m < t.scene.markers.size(); ++m) {
      t.views[c][m] = MarkerView();
      for (size_t k = 0; k < at.markers.size(); ++k)
        if (at.markers[k].label == t.scene.markers[m].label) t.views[c][m] = views[k];
    }
  }
  return t;
}

FrameTruth SyntheticWorld::TruthOf(int64_t frame, Scene scene, int only_camera) const {
  FrameTruth t;
  t.frame = frame;
  t.timestamp_ns = static_cast<int64_t>(std::llround(frame * 1e9 / fps_));
  t.scene = std::move(scene);
  const size_t n_cam = rig_.cameras.size();
  t.views.assign(n_cam, std::vector<MarkerView>(t.scene.markers.size()));
  t.dropped.assign(n_cam, false);
  t.camera_timestamp_ns.resize(n_cam);
  for (size_t c = 0; c < n_cam; ++c) {
    t.camera_timestamp_ns[c] = CameraTimeNs(static_cast<int>(c), frame);
    if (options_.render.drop_probability > 0) {
      const double u = (Hash3(options_.motion.seed, frame, c + 1000) >> 11) * 0x1.0p-53;
      t.dropped[c] = u < options_.render.drop_probability;
    }
    if (only_camera >= 0 && static_cast<size_t>(only_camera) != c) continue;
    ComputeViews(c, t.scene, &t.views[c]);
  }
  return t;
}

void SyntheticWorld::ComputeViews(size_t c, const Scene& scene,
                                  std::vector<MarkerView>* views) const {
  const PinholeCamera& cam = rig_.cameras[c];
  const Eigen::Vector3d centre = cam.Center();
  views->assign(scene.markers.size(), MarkerView());
  for (size_t m = 0; m < scene.markers.size(); ++m) {
    const SceneMarker& mk = scene.markers[m];
    MarkerView& v = (*views)[m];
    if (!options_.Worn(mk.label)) continue;
    const Eigen::Vector3d p_cam = cam.CamFromWorld(mk.position);
    if (p_cam.z() <= mk.radius * 2 || !cam.Project(mk.position, &v.uv)) continue;
    const double d2 = p_cam.squaredNorm() - mk.radius * mk.radius;
    v.radius_px = 0.5 * (cam.fx + cam.fy) * mk.radius / std::sqrt(std::max(d2, 1e-9));
    if (!cam.InImage(v.uv, v.radius_px + 1)) continue;
    bool hidden = false;
    if (options_.render.occlusion) {
      // The ray from the camera to the near side of the marker passes through a finger.
      const Eigen::Vector3d to_cam = (centre - mk.position).normalized();
      const Eigen::Vector3d near = mk.position + mk.radius * to_cam;
      for (const Capsule& cap : scene.occluders) {
        if (SegmentSegmentDistance(centre, near, cap.a, cap.b) < cap.radius) {
          hidden = true;
          break;
        }
      }
    }
    v.visible = !hidden;
  }
}

void SyntheticWorld::Render(int cam_index, const FrameTruth& truth, uint8_t* out,
                            int stride) const {
  const PinholeCamera& cam = rig_.cameras[cam_index];
  const RenderOptions& r = options_.render;
  // Noise is precomputed: each frame copies the bank from a pseudo-random, cache-line aligned
  // offset.
  const size_t offset =
      (Hash3(options_.motion.seed, truth.frame, cam_index) % bank_frame_) & ~size_t{63};
  const uint8_t* src = noise_bank_.data() + offset;
  if (stride == cam.width) {
    std::memcpy(out, src, static_cast<size_t>(cam.width) * cam.height);
  } else {
    for (int y = 0; y < cam.height; ++y)
      std::memcpy(out + static_cast<size_t>(y) * stride, src + static_cast<size_t>(y) * cam.width,
                  cam.width);
  }
  const auto& views = truth.views[cam_index];
  if (r.real.on) {
    const uint64_t seed = options_.motion.seed;
    auto unit = [&](uint64_t a, uint64_t b) { return (Hash3(seed, a, b) >> 11) * 0x1.0p-53; };
    AddSlope(out, cam.width, cam.height, stride, r.real.slope, 2 * M_PI * unit(0x51, cam_index));
    auto look = [&](uint64_t id) {
      BlobLook l;
      l.aspect = 1 + (r.real.max_aspect - 1) * unit(id, cam_index);
      l.angle = M_PI * unit(id + 7777, cam_index);
      l.halo = r.real.halo;
      l.halo_sigma = r.real.halo_sigma_px;
      return l;
    };
    for (size_t k = 0; k < static_strays_[cam_index].size(); ++k) {
      const Spot& s = static_strays_[cam_index][k];
      DrawMarkerBlob(out, cam.width, cam.height, stride, s.uv, s.radius_px, s.peak * r.real.gain,
                     r.blur_px, look(100000 + k));
    }
    for (size_t m = 0; m < views.size(); ++m) {
      if (!views[m].visible) continue;
      DrawMarkerBlob(out, cam.width, cam.height, stride, views[m].uv, views[m].radius_px,
                     r.marker_peak * r.real.gain, r.blur_px, look(m));
    }
    return;
  }
  for (const Spot& s : static_strays_[cam_index])
    DrawMarkerDisc(out, cam.width, cam.height, stride, s.uv, s.radius_px, s.peak, r.blur_px);
  for (size_t m = 0; m < views.size(); ++m) {
    if (!views[m].visible) continue;
    DrawMarkerDisc(out, cam.width, cam.height, stride, views[m].uv, views[m].radius_px,
                   r.marker_peak, r.blur_px);
  }
}

}  // namespace yubi
