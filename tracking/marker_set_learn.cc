#include "tracking/marker_set_learn.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <functional>
#include <iomanip>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

#include "util/error.h"

namespace yubi {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The value at quantile q of sorted values.
double Quantile(const std::vector<float>& sorted, double q) {
  const double x = q * static_cast<double>(sorted.size() - 1);
  const size_t i = static_cast<size_t>(std::floor(x));
  const size_t j = std::min(sorted.size() - 1, i + 1);
  return sorted[i] + (x - static_cast<double>(i)) * (sorted[j] - sorted[i]);
}

struct Spread {
  int64_t n = 0;
  double median = 0, sd = 0, lo = 0, hi = 0, min = 0, max = 0;
};

// Median, robust spread and trimmed range of the samples (sorted in place).
Spread Describe(std::vector<float>* v, double trim) {
  Spread s;
  s.n = static_cast<int64_t>(v->size());
  if (v->empty()) return s;
  std::sort(v->begin(), v->end());
  s.median = Quantile(*v, 0.5);
  s.lo = Quantile(*v, trim);
  s.hi = Quantile(*v, 1 - trim);
  s.min = v->front();
  s.max = v->back();
  std::vector<float> dev(v->size());
  for (size_t i = 0; i < v->size(); ++i) dev[i] = std::abs((*v)[i] - static_cast<float>(s.median));
  std::sort(dev.begin(), dev.end());
  s.sd = 1.4826 * Quantile(dev, 0.5);
  return s;
}

}  // namespace

bool MarkerSetLearnOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = "marker set learning: " + m;
    return false;
  };
  if (!(marker_diameter_mm > 0 && marker_diameter_mm < 100))
    return fail("the marker diameter must be in (0, 100) mm");
  if (min_samples < 2) return fail("min_samples must be >= 2");
  if (!(link_sd_mm >= 0)) return fail("link_sd_mm must be >= 0");
  if (!(sd_floor_mm > 0)) return fail("sd_floor_mm must be positive");
  if (!(margin_mm >= 0)) return fail("margin_mm must be >= 0");
  if (!(angle_margin_deg >= 0 && angle_margin_deg <= 90))
    return fail("angle_margin_deg must be in [0, 90]");
  if (!(trim >= 0 && trim < 0.5)) return fail("trim must be in [0, 0.5)");
  if (!(scale_tolerance >= 0 && scale_tolerance < 0.5))
    return fail("scale_tolerance must be in [0, 0.5)");
  return true;
}

MarkerSet LearnMarkerSet(const std::vector<MarkerFrame>& frames,
                         const std::vector<std::string>& labels, const MarkerSetLearnOptions& o,
                         MarkerSetLearnReport* report) {
  std::string error;
  if (!o.IsValid(&error)) throw InputError(error);
  const int k = static_cast<int>(labels.size());
  if (k < 2) throw InputError("a marker set is learnt for at least two labels");
  if (k > kMaxMarkers)
    throw InputError("a marker set holds at most " + std::to_string(kMaxMarkers) + " markers, " +
                     std::to_string(k) + " labels asked for");
  std::unordered_map<std::string, int> index;
  for (int i = 0; i < k; ++i) {
    if (!IsValidMarkerLabel(labels[i]))
      throw InputError("label '" + labels[i] + "' is not usable in a marker set");
    if (!index.emplace(labels[i], i).second)
      throw InputError("label '" + labels[i] + "' is asked for twice");
  }

  // Each frame's measured position of every label (NaN: none, or the label twice).
  const size_t nf = frames.size();
  std::vector<Eigen::Vector3d> pos(nf * k, Eigen::Vector3d::Constant(kNaN));
  std::vector<int64_t> seen(k, 0);
  std::vector<int> count(k);
  for (size_t f = 0; f < nf; ++f) {
    std::fill(count.begin(), count.end(), 0);
    for (const MarkerPoint& p : frames[f].points) {
      const auto it = index.find(p.label);
      if (it == index.end() || p.filled || !p.position.allFinite()) continue;
      pos[f * k + it->second] = ++count[it->second] == 1 ? p.position : Eigen::Vector3d(kNaN, 0, 0);
    }
    for (int i = 0; i < k; ++i) seen[i] += count[i] == 1;
  }
  for (int i = 0; i < k; ++i)
    if (seen[i] == 0)
      throw InputError("label '" + labels[i] + "' is never measured in the capture (" +
                       std::to_string(nf) + " frames)");
  auto at = [&](size_t f, int i) -> const Eigen::Vector3d& { return pos[f * k + i]; };
  auto has = [&](size_t f, int i) { return !std::isnan(pos[f * k + i][0]); };

  // Every pair's distance.
  std::vector<Spread> pair(static_cast<size_t>(k) * k);
  std::vector<float> d;
  for (int a = 0; a < k; ++a)
    for (int b = a + 1; b < k; ++b) {
      d.clear();
      for (size_t f = 0; f < nf; ++f)
        if (has(f, a) && has(f, b)) d.push_back(static_cast<float>((at(f, a) - at(f, b)).norm()));
      pair[a * k + b] = pair[b * k + a] = Describe(&d, o.trim);
    }
  auto usable = [&](int a, int b) { return pair[a * k + b].n >= o.min_samples; };
  // Most constant first; a shorter distance breaks ties.
  auto weight = [&](int a, int b) { return pair[a * k + b].sd + 1e-3 * pair[a * k + b].median; };

  // The tree of the most constant distances (Prim).
  std::vector<char> in_tree(k, 0);
  std::vector<int> parent(k, -1);
  std::vector<double> best(k, std::numeric_limits<double>::infinity());
  std::vector<std::vector<int>> adj(k);
  best[0] = 0;
  for (int step = 0; step < k; ++step) {
    int u = -1;
    for (int i = 0; i < k; ++i)
      if (!in_tree[i] && std::isfinite(best[i]) && (u < 0 || best[i] < best[u])) u = i;
    if (u < 0) {
      std::string out;
      for (int i = 0; i < k; ++i)
        if (!in_tree[i]) out += (out.empty() ? "" : ", ") + labels[i];
      throw InputError("markers " + out + " are never measured together with the others in " +
                       std::to_string(o.min_samples) +
                       " frames: no distance joins them to the set");
    }
    in_tree[u] = 1;
    if (parent[u] >= 0) {
      adj[u].push_back(parent[u]);
      adj[parent[u]].push_back(u);
    }
    for (int v = 0; v < k; ++v)
      if (!in_tree[v] && usable(u, v) && weight(u, v) < best[v]) {
        best[v] = weight(u, v);
        parent[v] = u;
      }
  }

  // Its centre: the marker with the fewest segments to the farthest one.
  auto eccentricity = [&](int r) {
    std::vector<int> dist(k, -1), queue{r};
    dist[r] = 0;
    int far = 0;
    for (size_t q = 0; q < queue.size(); ++q)
      for (int v : adj[queue[q]])
        if (dist[v] < 0) {
          dist[v] = dist[queue[q]] + 1;
          far = std::max(far, dist[v]);
          queue.push_back(v);
        }
    return far;
  };
  int root = 0;
  for (int i = 1; i < k; ++i) {
    const int e = eccentricity(i), er = eccentricity(root);
    if (e < er || (e == er && adj[i].size() > adj[root].size())) root = i;
  }
  for (auto& n : adj) std::sort(n.begin(), n.end());

  MarkerSet set;
  set.name = o.name;
  set.marker_diameter_mm = o.marker_diameter_mm;
  set.scale_min = 1 - o.scale_tolerance;
  set.scale_max = 1 + o.scale_tolerance;
  for (const std::string& l : labels) {
    std::string name = l;
    std::replace(name.begin(), name.end(), '_', ' ');
    set.markers.push_back({l, name});
  }
  // Chains: from the root outwards, the first branch continuing the chain it is on, the others
  // starting their own at the branching marker.
  std::vector<std::vector<int>> chains;
  std::function<void(int, int, int)> walk = [&](int node, int from, int chain) {
    bool first = true;
    for (int next : adj[node]) {
      if (next == from) continue;
      int c = chain;
      if (!first || c < 0) {
        chains.push_back({node});
        c = static_cast<int>(chains.size()) - 1;
      }
      first = false;
      chains[c].push_back(next);
      walk(next, node, c);
    }
  };
  walk(root, -1, -1);
  auto add_segment = [&](int a, int b) {
    const Spread& s = pair[a * k + b];
    MarkerSet::Segment g;
    g.from = a;
    g.to = b;
    g.nominal_mm = s.median;
    g.sd_mm = std::max(s.sd, o.sd_floor_mm);
    g.min_mm = std::max(0.1, s.lo - o.margin_mm);
    g.max_mm = s.hi + o.margin_mm;
    set.segments.push_back(g);
  };
  for (auto& c : chains) {
    std::reverse(c.begin(), c.end());
    for (size_t j = 1; j < c.size(); ++j) add_segment(c[j - 1], c[j]);
    set.chains.push_back({labels[c.front()], c});
  }
  const size_t on_chains = set.segments.size();
  for (int a = 0; a < k; ++a)
    for (int b = a + 1; b < k; ++b)
      if (set.FindSegment(a, b) < 0 && usable(a, b) && pair[a * k + b].sd <= o.link_sd_mm)
        add_segment(a, b);

  // Angles between the segments at each marker.
  std::vector<std::vector<int>> nb(k);
  for (const MarkerSet::Segment& g : set.segments) {
    nb[g.from].push_back(g.to);
    nb[g.to].push_back(g.from);
  }
  std::vector<float> ang;
  for (int m = 0; m < k; ++m) {
    std::sort(nb[m].begin(), nb[m].end());
    for (size_t i = 0; i < nb[m].size(); ++i)
      for (size_t j = i + 1; j < nb[m].size(); ++j) {
        const int a = nb[m][i], b = nb[m][j];
        ang.clear();
        for (size_t f = 0; f < nf; ++f) {
          if (!has(f, m) || !has(f, a) || !has(f, b)) continue;
          const Eigen::Vector3d u = at(f, a) - at(f, m), v = at(f, b) - at(f, m);
          const double nn = u.norm() * v.norm();
          if (nn <= 1e-9) continue;
          ang.push_back(
              static_cast<float>(std::acos(std::clamp(u.dot(v) / nn, -1.0, 1.0)) * 180 / M_PI));
        }
        if (static_cast<int>(ang.size()) < o.min_samples) continue;
        const Spread s = Describe(&ang, o.trim);
        const double lo = std::max(0.0, s.lo - o.angle_margin_deg);
        const double hi = std::min(180.0, s.hi + o.angle_margin_deg);
        if (lo <= 0 && hi >= 180) continue;
        set.angles.push_back({m, a, b, std::floor(lo * 10) / 10, std::ceil(hi * 10) / 10});
      }
  }
  if (!set.IsValid(&error)) throw std::logic_error("learnt marker set is not valid: " + error);

  if (report) {
    *report = {};
    report->frames = static_cast<int64_t>(nf);
    for (int i = 0; i < k; ++i) report->markers.push_back({labels[i], seen[i]});
    for (size_t g = 0; g < set.segments.size(); ++g) {
      const MarkerSet::Segment& seg = set.segments[g];
      const Spread& s = pair[seg.from * k + seg.to];
      report->segments.push_back({labels[seg.from], labels[seg.to], s.n, s.median, s.sd, s.min,
                                  s.max,
                                  g < on_chains ? MarkerSetLearnReport::Distance::kChain
                                                : MarkerSetLearnReport::Distance::kLink});
    }
    for (const MarkerSet::Chain& c : set.chains) {
      std::string t = c.name + ":";
      for (size_t j = 0; j < c.markers.size(); ++j) t += (j ? "-" : " ") + labels[c.markers[j]];
      report->chains.push_back(t);
    }
    report->angles = static_cast<int>(set.angles.size());
  }
  return set;
}

std::string MarkerSetLearnReport::ToText() const {
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(2);
  os << "frames        " << frames << "\n";
  os << "markers       ";
  for (size_t i = 0; i < markers.size(); ++i)
    os << (i ? ", " : "") << markers[i].label << " (" << markers[i].frames << ")";
  os << "\n";
  for (const std::string& c : chains) os << "chain         " << c << "\n";
  os << "segment                          kind   samples   median      sd    seen min..max\n";
  for (const Distance& s : segments) {
    std::string name = s.from + "-" + s.to;
    name.resize(std::max<size_t>(name.size(), 32), ' ');
    os << name << " " << (s.kind == Distance::kChain ? "chain" : "link ") << " " << std::setw(9)
       << s.samples << " " << std::setw(8) << s.median_mm << " " << std::setw(7) << s.sd_mm << " "
       << std::setw(8) << s.min_seen_mm << ".." << s.max_seen_mm << "\n";
  }
  os << "angles        " << angles << "\n";
  return os.str();
}

}  // namespace yubi
