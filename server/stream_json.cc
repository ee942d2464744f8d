#include "server/stream_json.h"

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

namespace yubi {
namespace {

std::string Fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3f", v);
  return buf;
}

std::string Dump(const nlohmann::json& j) {
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace

std::string FrameJson(const FrameSet& set, const MarkerFrame& m, const HandJoints& hand,
                      int64_t latency_us, const FrameJsonOptions& options) {
  // Built by hand: this runs for every frame set, and an allocation-light writer keeps latency low.
  std::string out;
  out.reserve(2048);
  out += "{\"schema\":\"yubi.frame/2\",\"frame\":" + std::to_string(set.frame) +
         ",\"timestamp_ns\":" + std::to_string(set.timestamp_ns) +
         ",\"latency_us\":" + std::to_string(latency_us) +
         ",\"cameras\":{\"expected\":" + std::to_string(set.cameras.size()) +
         ",\"present\":" + std::to_string(set.present) + "}" +
         ",\"dropped_sets\":" + std::to_string(set.dropped_sets);
  auto num = [&](double v) { out += std::isfinite(v) ? Fmt(v) : std::string("null"); };
  auto vec = [&](const Eigen::Vector3d& p) {
    out += "[" + Fmt(p.x()) + "," + Fmt(p.y()) + "," + Fmt(p.z()) + "]";
  };
  auto residual = [&](const MarkerPoint& p) {
    out += ",\"residual_mm\":";
    num(p.residual_mm);
    out += ",\"cameras\":" + std::to_string(p.cameras);
  };
  auto source = [&](PointSource s) {
    out += std::string(",\"source\":\"") + PointSourceName(s) + "\"";
  };
  out += ",\"markers\":[";
  bool first = true;
  for (const MarkerPoint& p : m.points) {
    if (p.label == "unlabeled") continue;
    out += first ? "" : ",";
    first = false;
    out += "{\"label\":\"" + p.label + "\",\"pos\":";
    vec(p.position);
    residual(p);
    if (p.filled) out += ",\"filled\":true";
    source(p.filled && p.source == PointSource::kMeasured ? PointSource::kPredicted : p.source);
    out += "}";
  }
  out += "],\"unlabeled\":[";
  first = true;
  for (const MarkerPoint& p : m.points) {
    if (p.label != "unlabeled") continue;
    out += first ? "" : ",";
    first = false;
    out += "{\"pos\":";
    vec(p.position);
    residual(p);
    out += "}";
  }
  out += "]";
  // Fingertips and their angles from the measured markers only.
  const LabelledMarkers& lm = hand.markers;
  auto measured = [&](int j) { return lm.Has(j) && hand.source[j] == PointSource::kMeasured; };
  out += ",\"fingertips\":{";
  first = true;
  for (const auto& [tip, base] : {std::pair<int, int>{0, 1}, std::pair<int, int>{8, 7}}) {
    if (!measured(tip)) continue;
    out += first ? "" : ",";
    first = false;
    out += std::string("\"") + JointLabel(tip) + "\":{\"pos\":";
    vec(lm.pos[tip]);
    if (measured(base)) {
      out += ",\"angles_deg\":";
      vec(PlaneAngles(lm.pos[tip] - lm.pos[base], options.angles));
    }
    out += "}";
  }
  // Every joint the model estimates: measured where the cameras saw it, else the model's estimate.
  const JointEstimate& est = hand.estimate;
  out += "},\"joints\":[";
  first = true;
  for (int k = 0; k < kNumOutputJoints; ++k) {
    const int j = kOutputJoints[k] - 1;
    if (!lm.Has(j)) continue;
    out += first ? "" : ",";
    first = false;
    out += std::string("{\"label\":\"") + JointLabel(j) + "\",\"pos\":";
    vec(lm.pos[j]);
    source(hand.source[j]);
    if (est.ok) {
      out += ",\"model_pos\":";
      vec(est.joints[k]);
      if (std::isfinite(hand.error_mm[k])) {
        out += ",\"model_error_mm\":";
        num(hand.error_mm[k]);
      }
    }
    out += "}";
  }
  out += "]";
  if (options.model && !est.ok) out += std::string(",\"joints_missing\":\"") + est.reason + "\"";
  out += ",\"flexion_deg\":{";
  for (int i = 0; i < kNumFlexions; ++i) {
    out += i ? ",\"" : "\"";
    out += FlexionName(i);
    out += "\":";
    num(hand.flexion_deg[i]);
  }
  out += "}";
  if (options.model) {
    out += ",\"model\":{\"ok\":";
    out += est.ok ? "true" : "false";
    out += ",\"fallback\":";
    out += est.fallback ? "true" : "false";
    out += ",\"filled\":" + std::to_string(hand.filled) + ",\"rms_error_mm\":";
    num(hand.rms_error_mm);
    out += "}";
  }
  out += "}";
  return out;
}

std::string StatusJson(const ServiceStatus& st) {
  using nlohmann::json;
  json cams = json::object();
  int streaming = 0;
  for (size_t index = 0; index < st.source.cameras.size(); ++index) {
    const CameraStats& s = st.source.cameras[index];
    const DetectionTotals d =
        index < st.source.detection.size() ? st.source.detection[index] : DetectionTotals{};
    streaming += s.state == CameraState::kStreaming;
    cams[s.name] = {{"state", CameraStateName(s.state)},
                    {"fps", std::round(s.fps * 10) / 10},
                    {"frames", s.frames},
                    {"dropped", s.dropped},
                    {"incomplete", s.incomplete},
                    {"lost", s.lost},
                    {"wrong_size", s.wrong_size},
                    {"shed", s.shed},
                    {"error", s.error},
                    {"detection",
                     {{"threshold", d.threshold},
                      {"background", std::round(double(d.background) * 10) / 10},
                      {"noise", std::round(double(d.noise) * 100) / 100},
                      {"rejected",
                       {{"area", d.rejected_area},
                        {"shape", d.rejected_shape},
                        {"contrast", d.rejected_contrast},
                        {"mask", d.rejected_mask},
                        {"over_max", d.dropped_over_max}}},
                      {"run_limit_frames", d.run_limit_frames}}}};
    if (index < st.source.camera_node.size() && !st.source.camera_node[index].empty())
      cams[s.name]["node"] = st.source.camera_node[index];
  }
  const auto& p = st.latency_us;
  json j = {{"schema", "yubi.status/1"},
            {"cameras", cams},
            {"cameras_streaming", streaming},
            {"pipeline",
             {{"fps", std::round(st.fps * 10) / 10},
              {"frames", st.frames},
              {"incomplete_sets", st.source.incomplete_sets},
              {"dropped_sets", st.source.dropped_sets},
              {"late", st.source.late},
              {"latency_us", {{"p50", p[0]}, {"p99", p[1]}, {"max", p[2]}}}}},
            {"endpoints", {{"pub", st.pub}, {"ctl", st.ctl}}}};
  if (!st.source.nodes.empty()) {
    json nodes = json::object();
    for (const SourceStatus::Node& n : st.source.nodes)
      nodes[n.name] = {{"endpoint", n.endpoint},
                       {"live", n.live},
                       {"silent_s", std::round(n.silent_s * 1000) / 1000},
                       {"cameras", n.cameras},
                       {"fps", std::round(n.fps * 10) / 10},
                       {"messages", n.messages},
                       {"bytes", n.bytes},
                       {"lost_messages", n.lost_messages},
                       {"errors", n.errors},
                       {"last_error", n.last_error},
                       {"rejoins", n.rejoins},
                       {"node_latency_us", std::round(n.node_latency_us)},
                       {"clock",
                        {{"ok", n.clock_ok},
                         {"offset_us", std::round(n.clock_offset_us * 10) / 10},
                         {"drift_ppm", std::round(n.clock_drift_ppm * 100) / 100},
                         {"jumps", n.clock_jumps},
                         {"rejected", n.clock_rejected}}}};
    j["nodes"] = nodes;
  }
  if (st.recording) {
    const RecordingSummary& rs = st.recording->summary;
    int64_t video = 0, skipped = 0, regions = 0;
    for (const auto& c : rs.cameras) {
      video += c.video;
      skipped += c.skipped;
      regions += c.regions;
    }
    j["recording"] = {{"dir", st.recording->dir},      {"frames", rs.sets},
                      {"video_every", rs.video_every}, {"video_frames", video},
                      {"skipped_images", skipped},     {"dropped_sets", rs.dropped_sets},
                      {"region_frames", regions}};
    if (!st.recording->error.empty()) j["recording"]["error"] = st.recording->error;
  }
  return Dump(j);
}

std::string RecordStopJson(const RecordingStatus& r) {
  using nlohmann::json;
  const RecordingSummary& s = r.summary;
  json cams = json::object();
  int64_t skipped = 0;
  for (const auto& c : s.cameras) {
    cams[c.name] = {
        {"ok", c.ok}, {"dropped", c.dropped}, {"video", c.video}, {"skipped", c.skipped}};
    skipped += c.skipped;
  }
  return Dump(json{{"ok", true},
                   {"dir", r.dir},
                   {"frames", s.sets},
                   {"dropped_sets", s.dropped_sets},
                   {"video_every", s.video_every},
                   {"video_hz", s.video_hz},
                   {"video_budget", s.video_budget},
                   {"skipped_images", skipped},
                   {"dropped_images", skipped},  // the name of schema 1's field: kept for clients
                   {"cameras", cams}});
}

}  // namespace yubi
