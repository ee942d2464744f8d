#include "tracking/trc.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <unordered_map>

#include "tracking/tab_text.h"
#include "util/error.h"

namespace yubi {

using tab_text::LineReader;
using tab_text::ParseNumber;
using tab_text::Split;
using tab_text::Trim;

MarkerRecording ReadTrc(const std::string& path) {
  LineReader r(path);
  std::string line;
  MarkerRecording rec;
  rec.format = "trc";
  if (!r.Next(&line)) r.Fail("empty file: not a TRC file");
  if (line.rfind("PathFileType", 0) != 0)
    r.Fail("not a TRC file (the first line does not start with PathFileType)");

  // Lines 2 and 3: keys and their values.
  if (!r.Next(&line)) r.Fail("the file ends before the header's key line");
  const std::vector<std::string> keys = Split(line);
  if (!r.Next(&line)) r.Fail("the file ends before the header's value line");
  const std::vector<std::string> values = Split(line);
  std::map<std::string, std::string> header;
  for (size_t i = 0; i < keys.size(); ++i)
    if (!Trim(keys[i]).empty()) header[Trim(keys[i])] = i < values.size() ? Trim(values[i]) : "";
  auto number = [&](const char* key) {
    const auto it = header.find(key);
    if (it == header.end()) r.Fail(std::string("the header has no ") + key);
    double v = 0;
    if (!ParseNumber(it->second, &v) || !std::isfinite(v))
      r.Fail(std::string(key) + " is '" + it->second + "', not a number");
    return v;
  };
  rec.frame_rate = number("DataRate");
  if (rec.frame_rate <= 0) r.Fail("DataRate must be positive");
  const double num_frames = number("NumFrames");
  const double num_markers = number("NumMarkers");
  if (!tab_text::FrameNumber(num_frames) || !tab_text::FrameNumber(num_markers) || num_markers < 1)
    r.Fail("NumFrames and NumMarkers must be whole numbers (and at least one marker)");
  const auto units = header.find("Units");
  if (units == header.end()) r.Fail("the header has no Units");
  const double to_mm = tab_text::MillimetresPer(units->second);
  if (to_mm == 0) r.Fail("Units '" + units->second + "' is not mm, cm or m");

  // Line 4: Frame#, Time, then each marker's name over its three columns.
  if (!r.Next(&line)) r.Fail("the file ends before the marker names");
  const std::vector<std::string> names = Split(line);
  if (names.size() < 2 || Trim(names[0]) != "Frame#" || Trim(names[1]) != "Time")
    r.Fail("the marker-name line must start with Frame# and Time");
  for (size_t i = 2; i < names.size(); ++i) {
    const std::string n = Trim(names[i]);
    if (n.empty()) continue;
    if ((i - 2) % 3 != 0)
      r.Fail("marker name '" + n + "' is not at the start of an X/Y/Z column triple");
    rec.labels.push_back(n);
  }
  if (rec.labels.size() != static_cast<size_t>(num_markers))
    r.Fail(std::to_string(rec.labels.size()) + " marker names for NumMarkers " +
           std::to_string(static_cast<int64_t>(num_markers)));
  std::unordered_map<std::string, int> seen;
  for (const std::string& l : rec.labels)
    if (seen[l]++) r.Fail("marker name '" + l + "' is given twice");
  if (!r.Next(&line)) r.Fail("the file ends before the X/Y/Z line");
  const size_t columns = 2 + 3 * rec.labels.size();

  while (r.Next(&line)) {
    if (Trim(line).empty()) continue;
    const std::vector<std::string> f = Split(line);
    size_t used = f.size();
    while (used > columns && Trim(f[used - 1]).empty()) --used;  // trailing tabs
    if (used > columns)
      r.Fail(std::to_string(used) + " fields; " + std::to_string(rec.labels.size()) +
             " markers make " + std::to_string(columns));
    double frame_no = 0, t = 0;
    if (!ParseNumber(f[0], &frame_no) || !tab_text::FrameNumber(frame_no))
      r.Fail("Frame# '" + f[0] + "' is not a frame number (a whole number from 0)");
    if (f.size() < 2 || !ParseNumber(f[1], &t) || !std::isfinite(t))
      r.Fail("Time '" + (f.size() < 2 ? std::string() : f[1]) + "' is not a number");
    MarkerFrame mf;
    mf.frame = static_cast<int64_t>(frame_no) - 1;
    mf.timestamp_ns = std::llround(t * 1e9);
    if (!rec.frames.empty() && mf.frame <= rec.frames.back().frame)
      r.Fail("Frame# " + f[0] + " does not follow the one before");
    for (size_t m = 0; m < rec.labels.size(); ++m) {
      double xyz[3];
      bool missing = false;
      for (size_t k = 0; k < 3; ++k) {
        const size_t c = 2 + 3 * m + k;
        const std::string field = c < f.size() ? f[c] : std::string();
        if (!ParseNumber(field, &xyz[k]))
          r.Fail("marker " + rec.labels[m] + ": '" + field + "' is not a number");
        if (!std::isfinite(xyz[k])) missing = true;
      }
      if (missing) continue;
      MarkerPoint p;
      p.label = rec.labels[m];
      p.position = Eigen::Vector3d(xyz[0], xyz[1], xyz[2]) * to_mm;
      mf.points.push_back(std::move(p));
    }
    rec.frames.push_back(std::move(mf));
  }
  if (rec.frames.size() != static_cast<size_t>(num_frames))
    r.Fail(std::to_string(rec.frames.size()) + " frames for NumFrames " +
           std::to_string(static_cast<int64_t>(num_frames)) + " (truncated?)");
  return rec;
}

MarkerWriteReport WriteTrc(const std::string& path, const std::vector<MarkerFrame>& frames,
                           const std::vector<std::string>& labels, double frame_rate) {
  if (!(frame_rate > 0) || !std::isfinite(frame_rate))
    throw InputError(path + ": the frame rate must be positive");
  if (labels.empty()) throw InputError(path + ": no labelled trajectories to write");
  std::unordered_map<std::string, size_t> column;
  for (size_t i = 0; i < labels.size(); ++i) {
    if (labels[i].empty() || labels[i].find_first_of("\t\n\r") != std::string::npos)
      throw InputError(path + ": label '" + labels[i] + "' cannot be a TRC marker name");
    if (!column.emplace(labels[i], i).second)
      throw InputError(path + ": label '" + labels[i] + "' is given twice");
  }
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw InputError(path + ": cannot be written");
  MarkerWriteReport report;
  report.labels = labels;
  report.frame_rate = frame_rate;
  report.frames = static_cast<int64_t>(frames.size());

  std::string s;
  auto num = [&s](double v) { tab_text::AppendNumber(&s, v); };
  const int64_t first = frames.empty() ? 1 : frames.front().frame + 1;
  s += "PathFileType\t4\t(X/Y/Z)\t" + std::filesystem::path(path).filename().string() + "\n";
  s += "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\t"
       "OrigNumFrames\n";
  num(frame_rate);
  s += '\t';
  num(frame_rate);
  s += '\t' + std::to_string(frames.size()) + '\t' + std::to_string(labels.size()) + "\tmm\t";
  num(frame_rate);
  s += '\t' + std::to_string(first) + '\t' + std::to_string(frames.size()) + "\n";
  s += "Frame#\tTime";
  for (const std::string& l : labels) s += "\t" + l + "\t\t";
  s += "\n\t";
  for (size_t i = 1; i <= labels.size(); ++i) {
    const std::string n = std::to_string(i);
    s += "\tX" + n + "\tY" + n + "\tZ" + n;
  }
  s += "\n\n";
  out << s;

  std::vector<const MarkerPoint*> row(labels.size());
  for (const MarkerFrame& f : frames) {
    std::fill(row.begin(), row.end(), nullptr);
    for (const MarkerPoint& p : f.points) {
      const auto it = column.find(p.label);
      if (it == column.end() || row[it->second] != nullptr) {
        ++report.points_left_out;
        continue;
      }
      row[it->second] = &p;
    }
    s.clear();
    s += std::to_string(f.frame + 1);
    s += '\t';
    num(static_cast<double>(f.timestamp_ns) / 1e9);
    for (const MarkerPoint* p : row) {
      if (p == nullptr) {
        s += "\t\t\t";
        continue;
      }
      for (int k = 0; k < 3; ++k) {
        s += '\t';
        num(p->position[k]);
      }
    }
    s += '\n';
    out << s;
  }
  out.close();
  if (!out) throw InputError(path + ": write failed");
  return report;
}

}  // namespace yubi
