#include "tracking/marker_set.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <numeric>
#include <sstream>

#include "util/error.h"

namespace yubi {
namespace {

constexpr const char* kFormat = "yubi.markerset/1";

// What a structural problem is about, so that FromYaml can point at the right node and IsValid
// can name it in words.
enum class Part {
  kMarkerLabel,     // index: marker
  kChain,           // index: chain
  kChainLabel,      // index: chain, sub: position in the chain
  kSegment,         // index: segment
  kSegmentNominal,  // index: segment
  kSegmentMin,      // index: segment
  kSegmentMax,      // index: segment
  kSegmentSd,       // index: segment
  kAngle,           // index: angle
  kAngleRange,      // index: angle
  kScale,
  kDiameter,
  kWorkspace,  // index: workspace
};
using FailFn = std::function<void(Part part, int index, int sub, const std::string& problem)>;

int Root(std::vector<int>& parent, int x) {
  while (parent[x] != x) x = parent[x] = parent[parent[x]];
  return x;
}

// The checks on the markers alone; calls fail for the first problem found and returns false.
bool CheckMarkers(const MarkerSet& s, const FailFn& fail) {
  const int n = s.size();
  if (n == 0) {
    fail(Part::kMarkerLabel, -1, 0, "a marker set needs at least one marker");
    return false;
  }
  if (n > kMaxMarkers) {
    fail(Part::kMarkerLabel, kMaxMarkers, 0,
         "too many markers (at most " + std::to_string(kMaxMarkers) + ")");
    return false;
  }
  for (int i = 0; i < n; ++i) {
    if (!IsValidMarkerLabel(s.markers[i].label)) {
      fail(Part::kMarkerLabel, i, 0,
           "label '" + s.markers[i].label +
               "' is not usable (1-32 printable characters without spaces, commas, semicolons or "
               "quotes, and not 'unlabeled')");
      return false;
    }
    for (int j = 0; j < i; ++j)
      if (s.markers[j].label == s.markers[i].label) {
        fail(Part::kMarkerLabel, i, 0, "duplicate label '" + s.markers[i].label + "'");
        return false;
      }
  }
  if (!(s.marker_diameter_mm > 0 && s.marker_diameter_mm < 100)) {
    fail(Part::kDiameter, 0, 0, "the marker diameter must be in (0, 100) mm");
    return false;
  }
  if (!(s.scale_min > 0.3 && s.scale_min <= 1 && s.scale_max >= 1 && s.scale_max < 3)) {
    fail(Part::kScale, 0, 0, "the scale range must hold 1 and lie within (0.3, 3)");
    return false;
  }
  return true;
}

// The checks on chains and segments, once the markers passed theirs.
bool CheckStructure(const MarkerSet& s, const FailFn& fail) {
  const int n = s.size();
  std::vector<int> in_use(n, 0);
  // Segments: known markers, not twice, sane lengths.
  for (size_t k = 0; k < s.segments.size(); ++k) {
    const MarkerSet::Segment& g = s.segments[k];
    const int i = static_cast<int>(k);
    if (g.from < 0 || g.from >= n || g.to < 0 || g.to >= n) {
      fail(Part::kSegment, i, 0, "segment names an unknown marker");
      return false;
    }
    if (g.from == g.to) {
      fail(Part::kSegment, i, 0, "a segment needs two different markers");
      return false;
    }
    for (size_t o = 0; o < k; ++o) {
      const MarkerSet::Segment& h = s.segments[o];
      if ((h.from == g.from && h.to == g.to) || (h.from == g.to && h.to == g.from)) {
        fail(Part::kSegment, i, 0,
             "segment " + s.label(g.from) + "-" + s.label(g.to) + " is given twice");
        return false;
      }
    }
    std::ostringstream os;
    if (!(std::isfinite(g.min_mm) && g.min_mm > 0)) {
      fail(Part::kSegmentMin, i, 0, "the shortest length must be positive");
      return false;
    }
    if (!(std::isfinite(g.max_mm) && g.max_mm < 10000)) {
      fail(Part::kSegmentMax, i, 0, "the longest length must be below 10 m");
      return false;
    }
    if (g.min_mm > g.max_mm) {
      os << "min_mm " << g.min_mm << " is greater than max_mm " << g.max_mm;
      fail(Part::kSegmentMin, i, 0, os.str());
      return false;
    }
    if (!(g.nominal_mm >= g.min_mm && g.nominal_mm <= g.max_mm)) {
      os << "nominal_mm " << g.nominal_mm << " is outside [" << g.min_mm << ", " << g.max_mm << "]";
      fail(Part::kSegmentNominal, i, 0, os.str());
      return false;
    }
    if (!(std::isfinite(g.sd_mm) && g.sd_mm > 0)) {
      fail(Part::kSegmentSd, i, 0, "sd_mm must be positive");
      return false;
    }
    in_use[g.from] = in_use[g.to] = 1;
  }
  // Chains: at least two markers, no marker twice, neighbours joined by a segment, and together
  // a forest. Shared edges (two chains running along the same segment) are not cycles.
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  std::vector<std::pair<int, int>> edges;
  for (size_t c = 0; c < s.chains.size(); ++c) {
    const MarkerSet::Chain& ch = s.chains[c];
    const int ci = static_cast<int>(c);
    if (ch.markers.size() < 2) {
      fail(Part::kChain, ci, 0, "a chain needs at least two markers");
      return false;
    }
    for (size_t j = 0; j < ch.markers.size(); ++j) {
      const int m = ch.markers[j];
      if (m < 0 || m >= n) {
        fail(Part::kChainLabel, ci, static_cast<int>(j), "unknown marker in chain");
        return false;
      }
      in_use[m] = 1;
      for (size_t o = 0; o < j; ++o)
        if (ch.markers[o] == m) {
          fail(Part::kChainLabel, ci, static_cast<int>(j),
               "chain '" + ch.name + "' visits " + s.label(m) + " twice (a cycle)");
          return false;
        }
      if (j == 0) continue;
      const int a = ch.markers[j - 1], b = m;
      if (s.FindSegment(a, b) < 0) {
        fail(Part::kChainLabel, ci, static_cast<int>(j),
             "chain '" + ch.name + "' joins " + s.label(a) + " and " + s.label(b) +
                 " but no segment gives their distance");
        return false;
      }
      const std::pair<int, int> e(std::min(a, b), std::max(a, b));
      bool known = false;
      for (const auto& x : edges) known = known || x == e;
      if (known) continue;
      edges.push_back(e);
      const int ra = Root(parent, a), rb = Root(parent, b);
      if (ra == rb) {
        fail(Part::kChainLabel, ci, static_cast<int>(j),
             "chain '" + ch.name + "' closes a cycle through " + s.label(a) + " and " + s.label(b) +
                 " with the other chains");
        return false;
      }
      parent[ra] = rb;
    }
  }
  for (size_t a = 0; a < s.angles.size(); ++a) {
    const MarkerSet::Angle& an = s.angles[a];
    const int ai = static_cast<int>(a);
    if (an.at < 0 || an.at >= n || an.a < 0 || an.a >= n || an.b < 0 || an.b >= n) {
      fail(Part::kAngle, ai, 0, "angle names an unknown marker");
      return false;
    }
    if (an.a == an.b || an.a == an.at || an.b == an.at) {
      fail(Part::kAngle, ai, 0, "an angle needs three different markers");
      return false;
    }
    if (s.FindSegment(an.at, an.a) < 0 || s.FindSegment(an.at, an.b) < 0) {
      fail(Part::kAngle, ai, 0,
           "an angle is between two segments: " + s.label(an.at) + "-" + s.label(an.a) + " and " +
               s.label(an.at) + "-" + s.label(an.b) + " must both be segments");
      return false;
    }
    if (!(an.min_deg >= 0 && an.max_deg <= 180 && an.min_deg <= an.max_deg)) {
      std::ostringstream os;
      os << "need 0 <= min_deg <= max_deg <= 180, got [" << an.min_deg << ", " << an.max_deg << "]";
      fail(Part::kAngleRange, ai, 0, os.str());
      return false;
    }
  }
  for (int i = 0; i < n; ++i)
    if (!in_use[i]) {
      fail(Part::kMarkerLabel, i, 0,
           "marker '" + s.markers[i].label +
               "' is in no chain and no segment: nothing would tell it apart");
      return false;
    }
  return true;
}

// Whether marker m is a free end: the first or last marker of a chain, and on no other chain.
bool IsFreeEnd(const MarkerSet& s, int m) {
  int on = 0;
  bool end = false;
  for (const MarkerSet::Chain& c : s.chains) {
    if (std::find(c.markers.begin(), c.markers.end(), m) == c.markers.end()) continue;
    ++on;
    end = !c.markers.empty() && (c.markers.front() == m || c.markers.back() == m);
  }
  return on == 1 && end;
}

bool CheckWorkspaces(const MarkerSet& s, const FailFn& fail) {
  const int n = s.size();
  for (size_t w = 0; w < s.workspaces.size(); ++w) {
    const MarkerSet::Workspace& ws = s.workspaces[w];
    const int i = static_cast<int>(w);
    auto in = [n](int m) { return m >= 0 && m < n; };
    if (!in(ws.marker)) {
      fail(Part::kWorkspace, i, 0, "unknown marker");
      return false;
    }
    if (!IsFreeEnd(s, ws.marker)) {
      fail(Part::kWorkspace, i, 0,
           "'" + s.label(ws.marker) +
               "' is not a free end (the first or last marker of one chain only): only a free end "
               "has a workspace");
      return false;
    }
    for (size_t v = 0; v < w; ++v)
      if (s.workspaces[v].marker == ws.marker) {
        fail(Part::kWorkspace, i, 0,
             "marker '" + s.label(ws.marker) + "' is given a second workspace");
        return false;
      }
    for (int a = 0; a < 3; ++a) {
      if (!in(ws.frame[a])) {
        fail(Part::kWorkspace, i, 0, "frame: unknown marker");
        return false;
      }
      if (ws.frame[a] == ws.marker) {
        fail(Part::kWorkspace, i, 0,
             "frame: '" + s.label(ws.marker) +
                 "' cannot be in the frame its workspace is seen from");
        return false;
      }
      if (IsFreeEnd(s, ws.frame[a])) {
        fail(Part::kWorkspace, i, 0,
             "frame: '" + s.label(ws.frame[a]) +
                 "' is a free end, which moves with its finger: a frame is three markers of the "
                 "back of the hand");
        return false;
      }
      for (int b = 0; b < a; ++b)
        if (ws.frame[a] == ws.frame[b]) {
          fail(Part::kWorkspace, i, 0,
               "frame: needs three different markers, '" + s.label(ws.frame[a]) + "' is twice");
          return false;
        }
    }
    if (!(ws.radius_mm >= 0.1 && ws.radius_mm <= 100)) {
      fail(Part::kWorkspace, i, 0, "radius_mm must be in [0.1, 100]");
      return false;
    }
    if (ws.points.empty()) {
      fail(Part::kWorkspace, i, 0, "has no points");
      return false;
    }
    for (const auto& p : ws.points)
      for (float c : p)
        if (!std::isfinite(c) || std::abs(c) > 10000) {
          fail(Part::kWorkspace, i, 0, "a point is not a finite position within 10 m");
          return false;
        }
  }
  return true;
}

bool CheckSet(const MarkerSet& s, const FailFn& fail) {
  return CheckMarkers(s, fail) && CheckStructure(s, fail) && CheckWorkspaces(s, fail);
}

// Shortest text of v rounded to `decimals` places: lengths are kept to 0.01 mm.
std::string Round(double v, int decimals = 2) {
  const double k = std::pow(10.0, decimals);
  std::ostringstream os;
  os.precision(12);
  os << std::round(v * k) / k;
  return os.str();
}

}  // namespace

bool IsValidMarkerLabel(std::string_view label) {
  if (label.empty() || label.size() > 32 || label == "unlabeled") return false;
  for (char c : label) {
    const unsigned char u = static_cast<unsigned char>(c);
    if (u <= ' ' || u == 0x7f || c == ',' || c == ';' || c == '"' || c == '\'') return false;
  }
  return true;
}

int MarkerSet::Find(std::string_view l) const {
  for (int i = 0; i < size(); ++i)
    if (markers[i].label == l) return i;
  return -1;
}

int MarkerSet::FindSegment(int a, int b) const {
  for (size_t k = 0; k < segments.size(); ++k) {
    const Segment& g = segments[k];
    if ((g.from == a && g.to == b) || (g.from == b && g.to == a)) return static_cast<int>(k);
  }
  return -1;
}

bool MarkerSet::IsValid(std::string* error) const {
  std::string msg;
  const bool ok = CheckSet(*this, [&](Part part, int index, int sub, const std::string& problem) {
    std::ostringstream os;
    switch (part) {
      case Part::kMarkerLabel:
        if (index >= 0) os << "markers[" << index << "]: ";
        break;
      case Part::kChain:
        os << "chains[" << index << "]: ";
        break;
      case Part::kChainLabel:
        os << "chains[" << index << "].labels[" << sub << "]: ";
        break;
      case Part::kSegment:
      case Part::kSegmentNominal:
      case Part::kSegmentMin:
      case Part::kSegmentMax:
      case Part::kSegmentSd:
        os << "segments[" << index << "]: ";
        break;
      case Part::kAngle:
      case Part::kAngleRange:
        os << "angles[" << index << "]: ";
        break;
      case Part::kScale:
        os << "scale_range: ";
        break;
      case Part::kDiameter:
        os << "marker_diameter_mm: ";
        break;
      case Part::kWorkspace:
        os << "workspaces[" << index << "]: ";
        break;
    }
    msg = os.str() + problem;
  });
  if (!ok && error) *error = msg;
  return ok;
}

MarkerSet MarkerSet::FromYaml(const YamlNode& root) {
  root.CheckKeys({"format", "name", "marker_diameter_mm", "scale_range", "end_clearance_mm",
                  "subject", "markers", "chains", "segments", "angles", "workspaces"});
  const YamlNode format = root["format"];
  if (format.AsString() != kFormat)
    format.Fail("expected format " + std::string(kFormat) + ", got '" + format.AsString() + "'");
  MarkerSet s;
  s.name = root.Get("name", std::string());
  s.marker_diameter_mm = root.Get("marker_diameter_mm", 5.0, 0.1, 99);
  s.end_clearance_mm = root.Get("end_clearance_mm", 0.0, 0.0, 500.0);
  if (root.Has("scale_range")) {
    const auto r = root["scale_range"].AsDoubles(2);
    s.scale_min = r[0];
    s.scale_max = r[1];
  }
  if (root.Has("subject")) {
    const YamlNode sub = root["subject"];
    sub.CheckKeys({"name", "frames", "scale"});
    s.has_subject = true;
    s.subject.name = sub.Get("name", std::string());
    s.subject.frames = sub.GetInt("frames", 0, 0, int64_t{1} << 40);
    s.subject.scale = sub.Get("scale", 1.0, 0.1, 10);
  }

  const YamlNode markers = root["markers"];
  markers.RequireSequence();
  for (size_t i = 0; i < markers.size(); ++i) {
    const YamlNode m = markers[i];
    m.CheckKeys({"label", "name"});
    s.markers.push_back({m["label"].AsString(), m.Get("name", std::string())});
  }
  auto resolve = [&](const YamlNode& n) {
    const int idx = s.Find(n.AsString());
    if (idx < 0) n.Fail("unknown label '" + n.AsString() + "' (not under markers)");
    return idx;
  };
  std::vector<YamlNode> chain_nodes, segment_nodes;
  if (root.Has("chains")) {
    const YamlNode chains = root["chains"];
    chains.RequireSequence();
    for (size_t c = 0; c < chains.size(); ++c) {
      const YamlNode ch = chains[c];
      ch.CheckKeys({"name", "labels"});
      Chain chain;
      chain.name = ch.Get("name", "chain " + std::to_string(c + 1));
      const YamlNode labels = ch["labels"];
      labels.RequireSequence();
      // Labels are resolved once the markers have passed their own checks (below).
      chain_nodes.push_back(ch);
      s.chains.push_back(std::move(chain));
    }
  }
  const YamlNode segments = root["segments"];
  segments.RequireSequence();
  for (size_t k = 0; k < segments.size(); ++k) {
    const YamlNode g = segments[k];
    g.CheckKeys({"from", "to", "nominal_mm", "min_mm", "max_mm", "tolerance_mm", "sd_mm"});
    segment_nodes.push_back(g);
    Segment seg;
    seg.nominal_mm = g["nominal_mm"].AsDouble(0, 10000);
    const bool range = g.Has("min_mm") || g.Has("max_mm");
    if (range && g.Has("tolerance_mm"))
      g["tolerance_mm"].Fail("give either min_mm and max_mm or tolerance_mm, not both");
    if (g.Has("tolerance_mm")) {
      const double tol = g["tolerance_mm"].AsDouble(0, 10000);
      seg.min_mm = seg.nominal_mm - tol;
      seg.max_mm = seg.nominal_mm + tol;
    } else {
      seg.min_mm = g["min_mm"].AsDouble(-1e9, 1e9);
      seg.max_mm = g["max_mm"].AsDouble(-1e9, 1e9);
    }
    seg.sd_mm = g.Has("sd_mm") ? g["sd_mm"].AsDouble(-1e9, 1e9)
                               : std::max(0.05, (seg.max_mm - seg.min_mm) / 4);
    s.segments.push_back(seg);
  }

  std::vector<YamlNode> angle_nodes;
  if (root.Has("angles")) {
    const YamlNode angles = root["angles"];
    angles.RequireSequence();
    for (size_t a = 0; a < angles.size(); ++a) {
      const YamlNode an = angles[a];
      an.CheckKeys({"at", "between", "min_deg", "max_deg"});
      an["between"].RequireSequence(2);
      angle_nodes.push_back(an);
      Angle angle;
      angle.min_deg = an.Get("min_deg", 0.0, -1e9, 1e9);
      angle.max_deg = an.Get("max_deg", 180.0, -1e9, 1e9);
      s.angles.push_back(angle);
    }
  }
  std::vector<YamlNode> workspace_nodes;
  if (root.Has("workspaces")) {
    const YamlNode list = root["workspaces"];
    list.RequireSequence();
    for (size_t w = 0; w < list.size(); ++w) {
      const YamlNode wn = list[w];
      wn.CheckKeys({"label", "frame", "radius_mm", "points"});
      wn["frame"].RequireSequence(3);
      const YamlNode pts = wn["points"];
      pts.RequireSequence();
      if (pts.size() == 0) pts.Fail("a workspace needs at least one point");
      workspace_nodes.push_back(wn);
      Workspace ws;
      ws.radius_mm = wn.Get("radius_mm", 8.0, 0.1, 100.0);
      ws.points.reserve(pts.size());
      for (size_t i = 0; i < pts.size(); ++i) {
        const std::vector<double> v = pts[i].AsDoubles(3);
        for (double c : v)
          if (std::abs(c) > 10000) pts[i].Fail("a point more than 10 m from the frame's origin");
        ws.points.push_back(
            {static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2])});
      }
      s.workspaces.push_back(std::move(ws));
    }
  }
  auto fail = [&](Part part, int index, int sub, const std::string& problem) {
    switch (part) {
      case Part::kMarkerLabel:
        if (index < 0 || index >= static_cast<int>(markers.size())) markers.Fail(problem);
        markers[index]["label"].Fail(problem);
      case Part::kChain:
        chain_nodes[index].Fail(problem);
      case Part::kChainLabel:
        chain_nodes[index]["labels"][sub].Fail(problem);
      case Part::kSegment:
        segment_nodes[index].Fail(problem);
      case Part::kSegmentNominal:
        segment_nodes[index]["nominal_mm"].Fail(problem);
      case Part::kSegmentMin:
      case Part::kSegmentMax: {
        const YamlNode& g = segment_nodes[index];
        const char* key = part == Part::kSegmentMin ? "min_mm" : "max_mm";
        if (g.Has(key)) g[key].Fail(problem);
        if (g.Has("tolerance_mm")) g["tolerance_mm"].Fail(problem);
        g.Fail(problem);
      }
      case Part::kSegmentSd:
        if (segment_nodes[index].Has("sd_mm")) segment_nodes[index]["sd_mm"].Fail(problem);
        segment_nodes[index].Fail(problem);
      case Part::kAngle:
        angle_nodes[index].Fail(problem);
      case Part::kAngleRange: {
        const YamlNode& an = angle_nodes[index];
        if (an.Has("min_deg")) an["min_deg"].Fail(problem);
        an.Fail(problem);
      }
      case Part::kScale:
        if (root.Has("scale_range")) root["scale_range"].Fail(problem);
        root.Fail(problem);
      case Part::kDiameter:
        if (root.Has("marker_diameter_mm")) root["marker_diameter_mm"].Fail(problem);
        root.Fail(problem);
      case Part::kWorkspace:
        workspace_nodes[index].Fail(problem);
    }
    root.Fail(problem);
  };
  // Markers first, so that a duplicate label is reported as such and not as an ambiguous chain.
  CheckMarkers(s, fail);
  for (size_t c = 0; c < chain_nodes.size(); ++c) {
    const YamlNode labels = chain_nodes[c]["labels"];
    for (size_t j = 0; j < labels.size(); ++j) s.chains[c].markers.push_back(resolve(labels[j]));
  }
  for (size_t k = 0; k < segment_nodes.size(); ++k) {
    s.segments[k].from = resolve(segment_nodes[k]["from"]);
    s.segments[k].to = resolve(segment_nodes[k]["to"]);
  }
  for (size_t a = 0; a < angle_nodes.size(); ++a) {
    s.angles[a].at = resolve(angle_nodes[a]["at"]);
    s.angles[a].a = resolve(angle_nodes[a]["between"][0]);
    s.angles[a].b = resolve(angle_nodes[a]["between"][1]);
  }
  CheckStructure(s, fail);
  for (size_t w = 0; w < workspace_nodes.size(); ++w) {
    s.workspaces[w].marker = resolve(workspace_nodes[w]["label"]);
    for (int a = 0; a < 3; ++a) s.workspaces[w].frame[a] = resolve(workspace_nodes[w]["frame"][a]);
  }
  CheckWorkspaces(s, fail);
  return s;
}

MarkerSet MarkerSet::Load(const std::string& path) { return FromYaml(YamlNode::LoadFile(path)); }

std::string MarkerSet::ToYamlString() const {
  // Written by hand rather than through YAML::Emitter so that each marker and segment stays on one
  // line, as in the shipped files; text values are quoted by the emitter.
  auto quote = [](const std::string& v) {
    YAML::Emitter e;
    e << YAML::DoubleQuoted << v;
    return std::string(e.c_str());
  };
  std::ostringstream os;
  os << "format: " << kFormat << "\n";
  os << "name: " << quote(name) << "\n";
  os << "marker_diameter_mm: " << Round(marker_diameter_mm) << "\n";
  if (scale_min != 1 || scale_max != 1)
    os << "scale_range: [" << Round(scale_min) << ", " << Round(scale_max) << "]\n";
  if (end_clearance_mm > 0) os << "end_clearance_mm: " << Round(end_clearance_mm) << "\n";
  if (has_subject) {
    os << "subject: {name: " << quote(subject.name) << ", frames: " << subject.frames
       << ", scale: " << Round(subject.scale, 4) << "}\n";
  }
  os << "markers:\n";
  for (const Marker& m : markers)
    os << "  - {label: " << quote(m.label) << ", name: " << quote(m.name) << "}\n";
  if (!chains.empty()) {
    os << "chains:\n";
    for (const Chain& c : chains) {
      os << "  - {name: " << quote(c.name) << ", labels: [";
      for (size_t j = 0; j < c.markers.size(); ++j)
        os << (j ? ", " : "") << quote(markers[c.markers[j]].label);
      os << "]}\n";
    }
  }
  os << "segments:\n";
  for (const Segment& g : segments) {
    os << "  - {from: " << quote(markers[g.from].label) << ", to: " << quote(markers[g.to].label)
       << ", nominal_mm: " << Round(g.nominal_mm) << ", min_mm: " << Round(g.min_mm)
       << ", max_mm: " << Round(g.max_mm) << ", sd_mm: " << Round(std::max(g.sd_mm, 0.01)) << "}\n";
  }
  if (!angles.empty()) {
    os << "angles:\n";
    for (const Angle& a : angles)
      os << "  - {at: " << quote(markers[a.at].label) << ", between: [" << quote(markers[a.a].label)
         << ", " << quote(markers[a.b].label) << "], min_deg: " << Round(a.min_deg, 1)
         << ", max_deg: " << Round(a.max_deg, 1) << "}\n";
  }
  if (!workspaces.empty()) {
    os << "workspaces:\n";
    for (const Workspace& w : workspaces) {
      os << "  - label: " << quote(markers[w.marker].label) << "\n    frame: [";
      for (int a = 0; a < 3; ++a) os << (a ? ", " : "") << quote(markers[w.frame[a]].label);
      os << "]\n    radius_mm: " << Round(w.radius_mm) << "\n    points:\n";
      for (const auto& p : w.points)
        os << "      - [" << Round(p[0], 1) << ", " << Round(p[1], 1) << ", " << Round(p[2], 1)
           << "]\n";
    }
  }
  return os.str();
}

void MarkerSet::Save(const std::string& path) const {
  std::ofstream out(path);
  if (!out) throw InputError(path + ": cannot be written");
  out << "# Marker set written by yubi; lengths are marker-to-marker distances in mm.\n"
      << ToYamlString();
  out.close();
  if (!out) throw InputError(path + ": writing failed");
}

}  // namespace yubi
