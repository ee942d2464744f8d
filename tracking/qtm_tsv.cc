#include "tracking/qtm_tsv.h"

#include <cctype>
#include <cmath>
#include <map>
#include <unordered_set>

#include "tracking/tab_text.h"
#include "util/error.h"

namespace yubi {

using tab_text::LineReader;
using tab_text::ParseNumber;
using tab_text::Split;
using tab_text::Trim;

namespace {

bool StartsWithDigit(const std::string& line) {
  const std::string t = Trim(line);
  return !t.empty() && (std::isdigit(static_cast<unsigned char>(t[0])) || t[0] == '-' ||
                        t[0] == '+' || t[0] == '.');
}

// Fields without the trailing empty ones QTM leaves after its last tab.
std::vector<std::string> Fields(const std::string& line) {
  std::vector<std::string> f = Split(line);
  while (!f.empty() && Trim(f.back()).empty()) f.pop_back();
  return f;
}

}  // namespace

MarkerRecording ReadQtmTsv(const std::string& path) {
  LineReader r(path);
  MarkerRecording rec;
  rec.format = "tsv";
  std::string line;
  std::map<std::string, std::vector<std::string>> header;
  std::map<std::string, int> header_line;
  bool have_line = false;
  while (r.Next(&line)) {
    if (Trim(line).empty()) continue;
    if (StartsWithDigit(line) || line.rfind("Frame\t", 0) == 0) {
      have_line = true;
      break;
    }
    std::vector<std::string> f = Split(line);
    const std::string key = Trim(f[0]);
    if (key.empty() ||
        key.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZ_0123456789") != std::string::npos)
      r.Fail("'" + key.substr(0, 40) +
             "' is not a QTM header key (NO_OF_FRAMES, FREQUENCY, MARKER_NAMES, …): not a QTM "
             "TSV export?");
    f.erase(f.begin());
    while (!f.empty() && Trim(f.back()).empty()) f.pop_back();
    header[key] = f;
    header_line[key] = r.line();
  }
  auto need = [&](const char* key) -> const std::vector<std::string>& {
    const auto it = header.find(key);
    if (it == header.end() || it->second.empty())
      throw InputError(path + ": the header has no " + key + ": not a QTM TSV export of markers");
    return it->second;
  };
  auto number = [&](const char* key) {
    const std::string& s = need(key)[0];
    double v = 0;
    if (!ParseNumber(s, &v) || !std::isfinite(v))
      throw InputError(path + ":" + std::to_string(header_line[key]) + ": " + key + " '" + s +
                       "' is not a number");
    return v;
  };
  const double frames = number("NO_OF_FRAMES");
  if (!tab_text::FrameNumber(frames))
    throw InputError(path + ":" + std::to_string(header_line["NO_OF_FRAMES"]) + ": NO_OF_FRAMES '" +
                     need("NO_OF_FRAMES")[0] + "' is not a frame count");
  rec.frame_rate = number("FREQUENCY");
  if (rec.frame_rate <= 0)
    throw InputError(path + ":" + std::to_string(header_line["FREQUENCY"]) +
                     ": FREQUENCY must be positive");
  if (const auto it = header.find("DATA_INCLUDED");
      it != header.end() && !it->second.empty() && Trim(it->second[0]) != "3D")
    throw InputError(path + ":" + std::to_string(header_line["DATA_INCLUDED"]) +
                     ": DATA_INCLUDED is " + it->second[0] + ": only 3D marker exports are read");
  for (const std::string& n : need("MARKER_NAMES")) rec.labels.push_back(Trim(n));
  std::unordered_set<std::string> seen;
  for (const std::string& l : rec.labels)
    if (l.empty() || !seen.insert(l).second)
      throw InputError(path + ":" + std::to_string(header_line["MARKER_NAMES"]) +
                       ": marker name '" + l + "' is empty or given twice");
  if (header.count("NO_OF_MARKERS") && number("NO_OF_MARKERS") != rec.labels.size())
    throw InputError(path + ":" + std::to_string(header_line["NO_OF_MARKERS"]) +
                     ": NO_OF_MARKERS " + need("NO_OF_MARKERS")[0] + " but " +
                     std::to_string(rec.labels.size()) + " MARKER_NAMES");

  // The column line, when there is one, must be Frame, Time and each marker's X Y Z in order.
  const size_t n = rec.labels.size();
  bool frame_time = false;
  if (have_line && !StartsWithDigit(line)) {
    const std::vector<std::string> cols = Fields(line);
    std::vector<std::string> expected = {"Frame", "Time"};
    for (const std::string& l : rec.labels)
      for (const char* axis : {" X", " Y", " Z"}) expected.push_back(l + axis);
    if (cols.size() != expected.size()) {
      r.Fail(std::to_string(cols.size()) + " columns; Frame, Time and X Y Z of " +
             std::to_string(n) + " markers make " + std::to_string(expected.size()) +
             " (only 3-D marker exports are read)");
    }
    for (size_t i = 0; i < cols.size(); ++i)
      if (Trim(cols[i]) != expected[i])
        r.Fail("column " + std::to_string(i + 1) + " is '" + cols[i] + "', expected '" +
               expected[i] + "' (only 3-D marker exports are read)");
    frame_time = true;
    have_line = r.Next(&line);
  }
  const size_t columns = (frame_time ? 2 : 0) + 3 * n;
  for (; have_line; have_line = r.Next(&line)) {
    if (Trim(line).empty()) continue;
    const std::vector<std::string> f = Fields(line);
    if (f.size() > columns)
      r.Fail(std::to_string(f.size()) + " fields; the columns are " + std::to_string(columns));
    MarkerFrame mf;
    size_t c = 0;
    if (frame_time) {
      double frame_no = 0, t = 0;
      if (f.size() < 2 || !ParseNumber(f[0], &frame_no) || !tab_text::FrameNumber(frame_no) ||
          !ParseNumber(f[1], &t) || !std::isfinite(t))
        r.Fail("the Frame and Time fields must be numbers (Frame a whole one from 0)");
      mf.frame = static_cast<int64_t>(frame_no) - 1;
      mf.timestamp_ns = std::llround(t * 1e9);
      c = 2;
    } else {
      mf.frame = static_cast<int64_t>(rec.frames.size());
      mf.timestamp_ns = std::llround(static_cast<double>(mf.frame) / rec.frame_rate * 1e9);
    }
    if (!rec.frames.empty() && mf.frame <= rec.frames.back().frame)
      r.Fail("frame " + std::to_string(mf.frame + 1) + " does not follow the one before");
    for (size_t m = 0; m < n; ++m) {
      double xyz[3];
      bool missing = false;
      for (size_t k = 0; k < 3; ++k, ++c) {
        const std::string field = c < f.size() ? f[c] : std::string();
        if (!ParseNumber(field, &xyz[k]))
          r.Fail("marker " + rec.labels[m] + ": '" + field + "' is not a number");
        if (!std::isfinite(xyz[k])) missing = true;
      }
      // Older exports write a gap as 0 0 0.
      if (missing || (xyz[0] == 0 && xyz[1] == 0 && xyz[2] == 0)) continue;
      MarkerPoint p;
      p.label = rec.labels[m];
      p.position = Eigen::Vector3d(xyz[0], xyz[1], xyz[2]);
      mf.points.push_back(std::move(p));
    }
    rec.frames.push_back(std::move(mf));
  }
  if (rec.frames.size() != static_cast<size_t>(frames))
    throw InputError(path + ": " + std::to_string(rec.frames.size()) +
                     " frames of data for NO_OF_FRAMES " + need("NO_OF_FRAMES")[0] +
                     " (truncated?)");
  return rec;
}

}  // namespace yubi
