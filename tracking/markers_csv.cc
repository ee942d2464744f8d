#include "tracking/markers_csv.h"

#include <algorithm>
#include <charconv>
#include <cmath>

#include "util/csv.h"
#include "util/error.h"

namespace yubi {
namespace {

// Shortest text that reads back as exactly the same double.
void AppendDouble(std::string* out, double v) {
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof(buf), v);
  out->append(buf, res.ptr);
}

}  // namespace

const char* PointSourceName(PointSource s) {
  switch (s) {
    case PointSource::kMeasured:
      return "measured";
    case PointSource::kPredicted:
      return "predicted";
    case PointSource::kModel:
      return "model";
  }
  return "?";
}

bool ParsePointSource(std::string_view name, PointSource* out) {
  for (PointSource s : {PointSource::kMeasured, PointSource::kPredicted, PointSource::kModel}) {
    if (name == PointSourceName(s)) {
      *out = s;
      return true;
    }
  }
  return false;
}

MarkersCsvWriter::MarkersCsvWriter(const std::string& path, const MarkersCsvOptions& options)
    : path_(path), options_(options), out_(path) {
  if (!out_) throw InputError(path + ": cannot be written");
  out_ << "frame,timestamp_ns,label,x,y,z";
  if (options_.quality_columns) out_ << ",residual_mm,cameras";
  if (options_.filled_column) out_ << ",filled";
  if (options_.source_column) out_ << ",source";
  out_ << "\n";
}

void MarkersCsvWriter::Write(const MarkerFrame& frame) {
  std::string line;
  for (const MarkerPoint& p : frame.points) {
    line.clear();
    line += std::to_string(frame.frame);
    line += ',';
    line += std::to_string(frame.timestamp_ns);
    line += ',';
    line += p.label;
    for (int i = 0; i < 3; ++i) {
      line += ',';
      AppendDouble(&line, p.position[i]);
    }
    if (options_.quality_columns) {
      line += ',';
      if (std::isfinite(p.residual_mm)) AppendDouble(&line, p.residual_mm);
      line += ',';
      line += std::to_string(p.cameras);
    }
    if (options_.filled_column) line += p.filled ? ",1" : ",0";
    if (options_.source_column) {
      line += ',';
      // A point flagged filled without a source was predicted (the tracker's gap filling).
      const PointSource s =
          p.filled && p.source == PointSource::kMeasured ? PointSource::kPredicted : p.source;
      line += PointSourceName(s);
    }
    line += '\n';
    out_ << line;
  }
}

void MarkersCsvWriter::Close() {
  if (closed_) return;
  closed_ = true;
  out_.flush();
  const bool ok = static_cast<bool>(out_);
  out_.close();
  if (!ok) throw InputError(path_ + ": write failed");
}

MarkersCsvWriter::~MarkersCsvWriter() {
  try {
    Close();
  } catch (const InputError&) {
    // A destructor must not throw; Close() reports the error to callers that want it.
  }
}

void WriteMarkersCsv(const std::string& path, const std::vector<MarkerFrame>& frames,
                     const MarkersCsvOptions& options) {
  MarkersCsvWriter writer(path, options);
  for (const MarkerFrame& f : frames) writer.Write(f);
  writer.Close();
}

std::vector<MarkerFrame> ReadMarkersCsv(const std::string& path) {
  CsvReader csv(path, {"frame", "timestamp_ns", "label", "x", "y", "z"});
  const int c_residual = csv.Column("residual_mm");
  const int c_cameras = csv.Column("cameras");
  const int c_filled = csv.Column("filled");
  const int c_source = csv.Column("source");

  std::vector<MarkerFrame> frames;
  std::vector<std::string> seen;  // labels of the current frame, but "unlabeled"
  std::vector<std::string> f;
  while (csv.Next(&f)) {
    const int64_t frame = csv.ToInt(f[0], "frame");
    if (frame < 0) csv.Fail("frame: must not be negative, got " + f[0]);
    const int64_t ts = csv.ToInt(f[1], "timestamp_ns");
    MarkerPoint p;
    p.label = f[2];
    if (p.label.empty()) csv.Fail("label: empty (an unnamed point is labelled 'unlabeled')");
    p.position =
        Eigen::Vector3d(csv.ToDouble(f[3], "x"), csv.ToDouble(f[4], "y"), csv.ToDouble(f[5], "z"));
    if (c_residual >= 0 && !f[c_residual].empty()) {
      p.residual_mm = csv.ToDouble(f[c_residual], "residual_mm");
      if (p.residual_mm < 0) csv.Fail("residual_mm: must not be negative, got " + f[c_residual]);
    }
    if (c_cameras >= 0 && !f[c_cameras].empty()) {
      const int64_t n = csv.ToInt(f[c_cameras], "cameras");
      if (n < 0 || n > 100000) csv.Fail("cameras: expected a camera count, got " + f[c_cameras]);
      p.cameras = static_cast<int>(n);
    }
    if (c_filled >= 0 && !f[c_filled].empty()) {
      if (f[c_filled] != "0" && f[c_filled] != "1")
        csv.Fail("filled: expected 0 or 1, got '" + f[c_filled] + "'");
      p.filled = f[c_filled] == "1";
      if (p.filled) p.source = PointSource::kPredicted;
    }
    if (c_source >= 0 && !f[c_source].empty()) {
      if (!ParsePointSource(f[c_source], &p.source))
        csv.Fail("source: expected measured, predicted or model, got '" + f[c_source] + "'");
      const bool filled = p.source != PointSource::kMeasured;
      if (c_filled >= 0 && !f[c_filled].empty() && filled != p.filled)
        csv.Fail("source: '" + f[c_source] + "' contradicts filled " + f[c_filled]);
      p.filled = filled;
    }

    if (frames.empty() || frame != frames.back().frame) {
      if (!frames.empty() && frame < frames.back().frame)
        csv.Fail("frame " + std::to_string(frame) + " after frame " +
                 std::to_string(frames.back().frame) +
                 ": rows must be grouped by frame in ascending order");
      frames.push_back(MarkerFrame{frame, ts, {}});
      seen.clear();
    } else if (ts != frames.back().timestamp_ns) {
      csv.Fail("timestamp_ns: frame " + std::to_string(frame) + " has two timestamps (" +
               std::to_string(frames.back().timestamp_ns) + " and " + f[1] + ")");
    }
    if (p.label != "unlabeled") {
      if (std::find(seen.begin(), seen.end(), p.label) != seen.end())
        csv.Fail("label: " + p.label + " appears twice in frame " + std::to_string(frame));
      seen.push_back(p.label);
    }
    frames.back().points.push_back(std::move(p));
  }
  return frames;
}

}  // namespace yubi
