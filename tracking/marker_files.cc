#include "tracking/marker_files.h"

#include <algorithm>
#include <bit>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <limits>
#include <string_view>
#include <unordered_map>
#include <unordered_set>

#include "tracking/c3d_reader.h"
#include "tracking/c3d_writer.h"
#include "tracking/qtm_tsv.h"
#include "tracking/trc.h"
#include "util/error.h"

namespace yubi {
namespace {

std::string Extension(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  for (char& c : e)
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  return e;
}

// Labels in natural order: runs of digits compare as numbers ("J2" before "J10").
bool NaturalLess(const std::string& a, const std::string& b) {
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    const bool da = std::isdigit(static_cast<unsigned char>(a[i])) != 0;
    const bool db = std::isdigit(static_cast<unsigned char>(b[j])) != 0;
    if (da && db) {
      size_t ei = i, ej = j;
      while (ei < a.size() && std::isdigit(static_cast<unsigned char>(a[ei]))) ++ei;
      while (ej < b.size() && std::isdigit(static_cast<unsigned char>(b[ej]))) ++ej;
      const std::string_view na = std::string_view(a).substr(i, ei - i);
      const std::string_view nb = std::string_view(b).substr(j, ej - j);
      const std::string_view ta = na.substr(std::min(na.find_first_not_of('0'), na.size()));
      const std::string_view tb = nb.substr(std::min(nb.find_first_not_of('0'), nb.size()));
      if (ta.size() != tb.size()) return ta.size() < tb.size();
      if (ta != tb) return ta < tb;
      i = ei;
      j = ej;
      continue;
    }
    if (a[i] != b[j]) return a[i] < b[j];
    ++i;
    ++j;
  }
  return a.size() - i < b.size() - j;
}

MarkerRecording FromC3d(const C3dFile& c3d) {
  if (c3d.points == 0)
    throw InputError(c3d.path + ": parameter POINT:USED is 0: the file holds no 3-D points (" +
                     std::to_string(c3d.analog_channels) + " analog channels only)");
  MarkerRecording rec;
  rec.format = "c3d";
  rec.frame_rate = c3d.frame_rate;
  // Trajectories need names, once each: an empty label gets its point number, a repeated one
  // its point number after it.
  std::unordered_set<std::string> seen;
  for (size_t i = 0; i < c3d.labels.size(); ++i) {
    std::string l = c3d.labels[i];
    if (l.empty()) l = "point" + std::to_string(i + 1);
    if (seen.count(l)) l += "_" + std::to_string(i + 1);
    seen.insert(l);
    rec.labels.push_back(l);
    rec.descriptions.push_back(i < c3d.descriptions.size() ? c3d.descriptions[i] : "");
  }
  bool any_residual = false;
  for (const auto& frame : c3d.frames)
    for (const C3dSample& s : frame) any_residual = any_residual || (s.valid && s.residual > 0);
  rec.frames.reserve(c3d.frames.size());
  for (size_t i = 0; i < c3d.frames.size(); ++i) {
    MarkerFrame mf;
    mf.frame = c3d.first_frame - 1 + static_cast<int64_t>(i);
    mf.timestamp_ns = std::llround(static_cast<double>(mf.frame) / c3d.frame_rate * 1e9);
    for (size_t p = 0; p < c3d.frames[i].size(); ++p) {
      const C3dSample& s = c3d.frames[i][p];
      if (!s.valid) continue;
      MarkerPoint mp;
      mp.label = rec.labels[p];
      mp.position = s.position;
      mp.camera_mask = s.camera_mask;
      mp.cameras = std::popcount(static_cast<unsigned>(s.camera_mask));
      if (s.residual > 0) {
        mp.residual_mm = s.residual;
      } else if (any_residual) {
        mp.filled = true;
        mp.source = PointSource::kPredicted;
      }
      mf.points.push_back(std::move(mp));
    }
    rec.frames.push_back(std::move(mf));
  }
  return rec;
}

MarkerWriteReport WriteC3dFile(const std::string& path, const std::vector<MarkerFrame>& frames,
                               const std::vector<std::string>& labels,
                               const std::vector<std::string>& descriptions, double rate) {
  MarkerWriteReport report;
  report.frame_rate = rate;
  std::unordered_map<std::string, size_t> column;
  C3dWriteOptions o;
  o.frame_rate = rate;
  for (size_t i = 0; i < labels.size(); ++i) {
    column.emplace(labels[i], i);
    std::string l = labels[i];
    std::replace(l.begin(), l.end(), ' ', '_');  // C3D labels hold no spaces
    o.labels.push_back(l);
    o.descriptions.push_back(i < descriptions.size() ? descriptions[i] : "");
  }
  report.labels = o.labels;
  // C3D frames are numbered implicitly, one after the other: frames absent from `frames` are
  // written empty.
  const int64_t first = frames.empty() ? 0 : frames.front().frame;
  const int64_t span = frames.empty() ? 0 : frames.back().frame - first + 1;
  if (span < static_cast<int64_t>(frames.size()) ||
      span > 16 * static_cast<int64_t>(frames.size()) + 100000)
    throw InputError(path + ": frame numbers " + std::to_string(first) + ".." +
                     std::to_string(frames.empty() ? 0 : frames.back().frame) +
                     " are not ascending, or too sparse for C3D's consecutive frames");
  bool any_residual = false;
  for (const MarkerFrame& f : frames)
    for (const MarkerPoint& p : f.points)
      any_residual = any_residual || (std::isfinite(p.residual_mm) && p.residual_mm > 0);
  const float unknown_residual = any_residual ? std::numeric_limits<float>::min() : 0.f;
  std::vector<std::vector<C3dPoint>> data(static_cast<size_t>(span),
                                          std::vector<C3dPoint>(labels.size()));
  int64_t prev = first - 1;
  for (const MarkerFrame& f : frames) {
    if (f.frame <= prev)
      throw InputError(path + ": frame " + std::to_string(f.frame) +
                       " does not follow the one before");
    prev = f.frame;
    std::vector<C3dPoint>& row = data[static_cast<size_t>(f.frame - first)];
    for (const MarkerPoint& p : f.points) {
      const auto it = column.find(p.label);
      if (it == column.end() || row[it->second].valid) {
        ++report.points_left_out;
        continue;
      }
      C3dPoint& c = row[it->second];
      c.valid = true;
      c.pos = p.position.cast<float>();
      const bool filled = p.filled || p.source != PointSource::kMeasured;
      c.camera_mask = static_cast<uint8_t>(p.camera_mask & 0x7F);  // C3D keeps 7 camera bits
      // 0 is C3D's "not measured"; a measured point of unknown residual keeps a non-zero one.
      if (filled) {
        c.residual_mm = 0.f;
      } else if (std::isfinite(p.residual_mm) && p.residual_mm > 0) {
        c.residual_mm = static_cast<float>(p.residual_mm);
      } else {
        c.residual_mm = unknown_residual;
      }
    }
  }
  WriteC3d(path, o, data);
  report.frames = span;
  return report;
}

}  // namespace

double EstimateFrameRate(const std::vector<MarkerFrame>& frames) {
  if (frames.size() < 2) return 0;
  const double df = static_cast<double>(frames.back().frame - frames.front().frame);
  const double dt = static_cast<double>(frames.back().timestamp_ns - frames.front().timestamp_ns);
  if (!(df > 0) || !(dt > 0)) return 0;
  const double rate = df / (dt * 1e-9);
  const double whole = std::round(rate);
  return whole > 0 && std::fabs(rate - whole) <= 1e-6 * whole ? whole : rate;
}

std::vector<std::string> TrajectoryLabels(const std::vector<MarkerFrame>& frames) {
  std::vector<std::string> labels;
  std::unordered_set<std::string> seen;
  for (const MarkerFrame& f : frames)
    for (const MarkerPoint& p : f.points)
      if (!p.label.empty() && p.label != "unlabeled" && seen.insert(p.label).second)
        labels.push_back(p.label);
  std::stable_sort(labels.begin(), labels.end(), NaturalLess);
  return labels;
}

MarkerRecording ReadMarkerRecording(const std::string& path, const MarkerReadOptions& options) {
  const std::string ext = Extension(path);
  if (ext == ".csv") {
    MarkerRecording rec;
    rec.format = "csv";
    rec.frames = ReadMarkersCsv(path);
    return rec;
  }
  if (ext == ".c3d") {
    C3dReadOptions o;
    o.allow_truncated = options.allow_truncated;
    return FromC3d(ReadC3d(path, o));
  }
  if (ext == ".trc") return ReadTrc(path);
  if (ext == ".tsv") return ReadQtmTsv(path);
  throw InputError(path + ": markers file type '" + ext +
                   "' is not known (.csv, .c3d, .trc or .tsv)");
}

std::vector<MarkerFrame> ReadMarkersFile(const std::string& path) {
  return ReadMarkerRecording(path).frames;
}

MarkerWriteReport WriteMarkerRecording(const std::string& path, const MarkerRecording& rec) {
  const std::string ext = Extension(path);
  if (ext == ".csv") {
    for (const MarkerFrame& f : rec.frames)
      for (const MarkerPoint& p : f.points)
        if (p.label.find_first_of(",\n\r") != std::string::npos)
          throw InputError(path + ": label '" + p.label +
                           "' holds a comma or line end, which a "
                           "markers CSV cannot hold");
    WriteMarkersCsv(path, rec.frames);
    MarkerWriteReport report;
    report.frames = static_cast<int64_t>(rec.frames.size());  // a CSV holds no frame rate
    return report;
  }
  if (ext != ".c3d" && ext != ".trc")
    throw InputError(path + ": markers file type '" + ext +
                     "' cannot be written (.csv, .c3d or .trc)");
  const double rate = rec.frame_rate > 0 ? rec.frame_rate : EstimateFrameRate(rec.frames);
  if (!(rate > 0))
    throw InputError(path +
                     ": the frame rate is not known (fewer than two frames, or "
                     "timestamps that do not increase): give it");
  const std::vector<std::string> labels =
      rec.labels.empty() ? TrajectoryLabels(rec.frames) : rec.labels;
  if (labels.empty()) throw InputError(path + ": no labelled trajectories to write");
  // Descriptions go with the file's own trajectories (a C3D read in), not with labels found here.
  const std::vector<std::string> none;
  const std::vector<std::string>& descriptions =
      !rec.labels.empty() && rec.descriptions.size() == rec.labels.size() ? rec.descriptions : none;
  if (ext == ".c3d") return WriteC3dFile(path, rec.frames, labels, descriptions, rate);
  return WriteTrc(path, rec.frames, labels, rate);
}

}  // namespace yubi
