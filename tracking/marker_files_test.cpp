#include "tracking/marker_files.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

#include "tracking/c3d_reader.h"
#include "tracking/evaluation.h"
#include "tracking/qtm_tsv.h"
#include "tracking/trc.h"
#include "util/error.h"
#include "util/testing/real_data.h"

namespace fs = std::filesystem;

namespace yubi {
namespace {

std::string TempPath(const std::string& name, const std::string& ext) {
  const fs::path p =
      fs::temp_directory_path() / ("yubi_markers_" + name + "_" + std::to_string(getpid()) + ext);
  fs::remove(p);
  return p.string();
}

std::string WriteText(const std::string& name, const std::string& ext, const std::string& text) {
  const std::string path = TempPath(name, ext);
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

void ExpectError(const std::string& path, const std::vector<std::string>& fragments) {
  try {
    ReadMarkerRecording(path);
    ADD_FAILURE() << "no error for " << path;
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << what;
    for (const std::string& f : fragments) EXPECT_NE(what.find(f), std::string::npos) << what;
  }
}

const MarkerPoint* Find(const MarkerFrame& f, const std::string& label) {
  for (const MarkerPoint& p : f.points)
    if (p.label == label) return &p;
  return nullptr;
}

// Every frame and point alike: numbers, times, labels, positions (as floats when `as_float`,
// what C3D keeps).
void ExpectSameFrames(const std::vector<MarkerFrame>& a, const std::vector<MarkerFrame>& b,
                      bool as_float) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].frame, b[i].frame) << i;
    ASSERT_EQ(a[i].timestamp_ns, b[i].timestamp_ns) << i;
    ASSERT_EQ(a[i].points.size(), b[i].points.size()) << "frame " << i;
    for (const MarkerPoint& p : a[i].points) {
      const MarkerPoint* q = Find(b[i], p.label);
      ASSERT_NE(q, nullptr) << "frame " << i << " " << p.label;
      if (as_float) {
        ASSERT_EQ(p.position.cast<float>(), q->position.cast<float>()) << i << " " << p.label;
      } else {
        ASSERT_EQ(p.position, q->position) << i << " " << p.label;
      }
    }
  }
}

// A small yubi session: J1..J3 with gaps, a filled point and unlabelled ones, at 240 Hz.
std::vector<MarkerFrame> YubiFrames() {
  std::vector<MarkerFrame> frames;
  for (int i = 0; i < 50; ++i) {
    MarkerFrame f;
    f.frame = i;
    f.timestamp_ns = std::llround(i * 1e9 / 240);
    for (int j = 0; j < 3; ++j) {
      if ((i + j) % 11 == 0) continue;  // a gap
      MarkerPoint p;
      p.label = "J" + std::to_string(j + 1);
      p.position = {10.125 * j + i / 3.0, -20.5 + i * 0.1, 300.0 + j};
      p.residual_mm = 0.1 + 0.01 * j;
      p.cameras = 3;
      p.camera_mask = 0x0B;
      if (i % 17 == 5 && j == 1) {
        p.filled = true;
        p.source = PointSource::kModel;
        p.residual_mm = std::nan("");
        p.cameras = 0;
        p.camera_mask = 0;
      }
      f.points.push_back(p);
    }
    if (i % 5 == 0)
      f.points.push_back({"unlabeled", {1, 2, 3}, 0.3, 2, false, PointSource::kMeasured, 0x03});
    frames.push_back(f);
  }
  return frames;
}

// ---------------------------------------------------------------------------------------------
// QTM TSV

TEST(QtmTsvReal, GloveCapture) {
  YUBI_REQUIRE_REAL_DATA(path, "qualisys_glove/recording_part1.tsv");
  const MarkerRecording rec = ReadMarkerRecording(path);
  EXPECT_EQ(rec.format, "tsv");
  EXPECT_EQ(rec.frame_rate, 100.0);
  ASSERT_EQ(rec.labels.size(), 21u);
  EXPECT_EQ(rec.labels.front(), "hand_top");
  EXPECT_EQ(rec.labels[3], "thumb_tip");
  EXPECT_EQ(rec.labels.back(), "pillow_right");
  ASSERT_EQ(rec.frames.size(), 3000u);
  EXPECT_EQ(rec.frames.front().frame, 0);  // the file's frame 1
  EXPECT_EQ(rec.frames.back().frame, 2999);
  EXPECT_EQ(rec.frames.back().timestamp_ns, 29'990'000'000);
  const MarkerPoint* top = Find(rec.frames.front(), "hand_top");
  ASSERT_NE(top, nullptr);
  EXPECT_EQ(top->position, Eigen::Vector3d(110.406, 135.075, 460.584));
  // The file's gaps (NaN triples): thumb_tip in 175 of 3000 frames (5.8 %), no other marker.
  std::map<std::string, int> missing;
  for (const MarkerFrame& f : rec.frames)
    for (const std::string& l : rec.labels)
      if (!Find(f, l)) ++missing[l];
  EXPECT_EQ(missing, (std::map<std::string, int>{{"thumb_tip", 175}}));
  std::printf("glove TSV: %zu markers, %zu frames at %g Hz, thumb_tip missing in %d (%.2f %%)\n",
              rec.labels.size(), rec.frames.size(), rec.frame_rate, missing["thumb_tip"],
              100.0 * missing["thumb_tip"] / rec.frames.size());

  // To C3D and TRC and back: the same frames (C3D keeps floats).
  for (const char* ext : {".c3d", ".trc"}) {
    const std::string out = TempPath("glove", ext);
    const MarkerWriteReport w = WriteMarkerRecording(out, rec);
    EXPECT_EQ(w.labels, rec.labels);
    EXPECT_EQ(w.points_left_out, 0);
    const MarkerRecording back = ReadMarkerRecording(out);
    EXPECT_EQ(back.frame_rate, 100.0);
    EXPECT_EQ(back.labels, rec.labels);
    ExpectSameFrames(rec.frames, back.frames, std::string(ext) == ".c3d");
    fs::remove(out);
  }
}

const char* kTsvHeader =
    "NO_OF_FRAMES\t3\nNO_OF_CAMERAS\t4\nNO_OF_MARKERS\t2\nFREQUENCY\t250\nNO_OF_ANALOG\t0\n"
    "ANALOG_FREQUENCY\t0\nDESCRIPTION\t--\nTIME_STAMP\t2024-01-01, 10:00:00.000\t1.0\n"
    "DATA_INCLUDED\t3D\nMARKER_NAMES\tA\tB\nTRAJECTORY_TYPES\tMeasured\tMeasured\n";

TEST(QtmTsv, ColumnsGapsAndOlderExports) {
  const std::string path = WriteText("ok", ".tsv",
                                     std::string(kTsvHeader) +
                                         "Frame\tTime\tA X\tA Y\tA Z\tB X\tB Y\tB Z\t\r\n"
                                         "1\t0.000\t1.5\t2\t3\t4\t5\t6\r\n"
                                         "2\t0.004\t1.5\t2\t3\t\t\t\r\n"
                                         "3\t0.008\tNaN\tNaN\tNaN\t-4\t-5\t-6\t\r\n");
  const MarkerRecording r = ReadQtmTsv(path);
  EXPECT_EQ(r.frame_rate, 250.0);
  EXPECT_EQ(r.labels, (std::vector<std::string>{"A", "B"}));
  ASSERT_EQ(r.frames.size(), 3u);
  EXPECT_EQ(r.frames[1].timestamp_ns, 4'000'000);
  EXPECT_EQ(r.frames[0].points.size(), 2u);
  ASSERT_EQ(r.frames[1].points.size(), 1u);
  EXPECT_EQ(r.frames[1].points[0].label, "A");
  ASSERT_EQ(r.frames[2].points.size(), 1u);
  EXPECT_EQ(r.frames[2].points[0].position, Eigen::Vector3d(-4, -5, -6));
  fs::remove(path);

  // Older exports: no column line, 0 0 0 for a gap, time from the frequency.
  const std::string old = WriteText("old", ".tsv",
                                    std::string(kTsvHeader) +
                                        "1\t2\t3\t0.000\t0.000\t0.000\n"
                                        "1\t2\t3\t4\t5\t6\n"
                                        "0\t0\t0\t4\t5\t6\n");
  const MarkerRecording o = ReadQtmTsv(old);
  ASSERT_EQ(o.frames.size(), 3u);
  EXPECT_EQ(o.frames[0].points.size(), 1u);
  EXPECT_EQ(o.frames[1].points.size(), 2u);
  EXPECT_EQ(o.frames[2].points.size(), 1u);
  EXPECT_EQ(o.frames[2].timestamp_ns, 8'000'000);
  fs::remove(old);
}

TEST(QtmTsv, OtherColumnsAndBadHeadersAreRefused) {
  struct Case {
    std::string text;
    std::vector<std::string> fragments;
  };
  const std::string rows =
      "1\t0\t1\t2\t3\t4\t5\t6\n2\t0.004\t1\t2\t3\t4\t5\t6\n3\t0.008\t1\t2\t3\t4\t5\t6\n";
  const std::vector<Case> cases = {
      // An export with a timecode column.
      {std::string(kTsvHeader) + "Frame\tTime\tSMPTE\tA X\tA Y\tA Z\tB X\tB Y\tB Z\n" + rows,
       {":12:", "9 columns", "only 3-D marker exports"}},
      // Markers in another order than MARKER_NAMES.
      {std::string(kTsvHeader) + "Frame\tTime\tB X\tB Y\tB Z\tA X\tA Y\tA Z\n" + rows,
       {":12:", "column 3 is 'B X', expected 'A X'"}},
      // A 6-DOF export.
      {"NO_OF_FRAMES\t3\nFREQUENCY\t100\nDATA_INCLUDED\t6D\nMARKER_NAMES\tA\n",
       {":3:", "DATA_INCLUDED is 6D"}},
      {"NO_OF_FRAMES\t3\nFREQUENCY\t100\n1\t2\t3\n", {"no MARKER_NAMES"}},
      {"NO_OF_FRAMES\t1e300\nFREQUENCY\t100\nMARKER_NAMES\tA\n",
       {":1:", "NO_OF_FRAMES '1e300' is not a frame count"}},
      {std::string(kTsvHeader) + "Frame\tTime\tA X\tA Y\tA Z\tB X\tB Y\tB Z\n" +
           "-5e200\t0\t1\t2\t3\t4\t5\t6\n",
       {":13:", "the Frame and Time fields must be numbers"}},
      {"Hello world\n", {":1:", "not a QTM header key"}},
      {std::string(kTsvHeader) + "Frame\tTime\tA X\tA Y\tA Z\tB X\tB Y\tB Z\n" +
           "1\t0\t1\t2\t3\t4\t5\t6\n",
       {"1 frames of data for NO_OF_FRAMES 3", "truncated"}},
      {std::string(kTsvHeader) + "Frame\tTime\tA X\tA Y\tA Z\tB X\tB Y\tB Z\n" +
           "1\t0\t1\t2\tx3\t4\t5\t6\n",
       {":13:", "marker A: 'x3' is not a number"}},
      {std::string(kTsvHeader) + "Frame\tTime\tA X\tA Y\tA Z\tB X\tB Y\tB Z\n" +
           "1\t0\t1\t2\t3\t4\t5\t6\t7\n",
       {":13:", "9 fields"}},
  };
  for (const Case& c : cases) {
    const std::string path = WriteText("bad", ".tsv", c.text);
    ExpectError(path, c.fragments);
    fs::remove(path);
  }
}

// ---------------------------------------------------------------------------------------------
// TRC

TEST(Trc, ReadsOpenSimsLayout) {
  // As OpenSim writes it: metres here, NaN and empty gaps, trailing tabs.
  const std::string path = WriteText(
      "opensim", ".trc",
      "PathFileType\t4\t(X/Y/Z)\twalk.trc\n"
      "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\t"
      "OrigNumFrames\n"
      "60.00\t60.00\t3\t2\tm\t60.00\t1\t3\n"
      "Frame#\tTime\tR.ASIS\t\t\tL.ASIS\t\t\t\n"
      "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\t\n"
      "\n"
      "1\t0.000000\t0.1\t0.9\t-0.25\t-0.1\t0.9\t-0.25\t\n"
      "2\t0.016667\tNaN\tNaN\tNaN\t-0.1\t0.9\t-0.25\n"
      "3\t0.033333\t0.1\t0.9\t-0.25\n");
  const MarkerRecording r = ReadMarkerRecording(path);
  EXPECT_EQ(r.format, "trc");
  EXPECT_EQ(r.frame_rate, 60.0);
  EXPECT_EQ(r.labels, (std::vector<std::string>{"R.ASIS", "L.ASIS"}));
  ASSERT_EQ(r.frames.size(), 3u);
  EXPECT_EQ(r.frames[0].frame, 0);
  EXPECT_EQ(r.frames[2].timestamp_ns, 33'333'000);
  ASSERT_EQ(r.frames[0].points.size(), 2u);
  EXPECT_EQ(r.frames[0].points[0].position, Eigen::Vector3d(100, 900, -250));
  ASSERT_EQ(r.frames[1].points.size(), 1u);
  EXPECT_EQ(r.frames[1].points[0].label, "L.ASIS");
  ASSERT_EQ(r.frames[2].points.size(), 1u);
  EXPECT_EQ(r.frames[2].points[0].label, "R.ASIS");
  fs::remove(path);
}

TEST(Trc, WrittenFileReadsBackBitForBit) {
  const std::vector<MarkerFrame> frames = YubiFrames();
  MarkerRecording rec;
  rec.frames = frames;
  const std::string path = TempPath("yubi", ".trc");
  const MarkerWriteReport w = WriteMarkerRecording(path, rec);
  EXPECT_EQ(w.labels, (std::vector<std::string>{"J1", "J2", "J3"}));
  EXPECT_EQ(w.frame_rate, 240.0);    // from the timestamps
  EXPECT_EQ(w.points_left_out, 10);  // the unlabelled points of every fifth frame
  const MarkerRecording back = ReadMarkerRecording(path);
  EXPECT_EQ(back.frame_rate, 240.0);
  std::vector<MarkerFrame> labelled = frames;
  for (MarkerFrame& f : labelled)
    std::erase_if(f.points, [](auto& p) { return p.label == "unlabeled"; });
  ExpectSameFrames(labelled, back.frames, false);
  fs::remove(path);
}

TEST(Trc, BadFilesAreNamedWithTheLine) {
  const std::string head =
      "PathFileType\t4\t(X/Y/Z)\tx.trc\n"
      "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n"
      "100\t100\t2\t1\tmm\n"
      "Frame#\tTime\tA\t\t\n"
      "\t\tX1\tY1\tZ1\n";
  struct Case {
    std::string text;
    std::vector<std::string> fragments;
  };
  const std::vector<Case> cases = {
      {"Frame#\tTime\n", {":1:", "not a TRC file"}},
      {"PathFileType\t4\n", {":1:", "ends before the header's key line"}},
      {"PathFileType\t4\nDataRate\tNumFrames\n100\t2\n", {":3:", "no NumMarkers"}},
      {"PathFileType\t4\nDataRate\tNumFrames\tNumMarkers\tUnits\n100\t2\t1\tparsec\n",
       {":3:", "Units 'parsec'"}},
      {"PathFileType\t4\nDataRate\tNumFrames\tNumMarkers\tUnits\n100\t2\t2\tmm\n"
       "Frame#\tTime\tA\t\t\n\t\tX1\tY1\tZ1\n",
       {":4:", "1 marker names for NumMarkers 2"}},
      {head + "1\t0\t1\t2\t3\n", {"1 frames for NumFrames 2", "truncated"}},
      {head + "1\t0\t1\t2\t3\n2\t0.01\t1\tfoo\t3\n", {":7:", "marker A: 'foo' is not a number"}},
      {head + "1\t0\t1\t2\t3\t4\n", {":6:", "6 fields"}},
      {head + "2\t0\t1\t2\t3\n1\t0.01\t1\t2\t3\n", {":7:", "does not follow"}},
      // Numbers no frame count or frame number can be (found by fuzz_trc).
      {head + "1e100\t0\t1\t2\t3\n", {":6:", "Frame# '1e100' is not a frame number"}},
      {"PathFileType\t4\nDataRate\tNumFrames\tNumMarkers\tUnits\n100\t1e300\t1\tmm\n",
       {":3:", "NumFrames and NumMarkers must be whole numbers"}},
  };
  for (const Case& c : cases) {
    const std::string path = WriteText("bad", ".trc", c.text);
    ExpectError(path, c.fragments);
    fs::remove(path);
  }
}

// ---------------------------------------------------------------------------------------------
// The entry point

TEST(MarkerFiles, EveryFormatByItsExtension) {
  const std::vector<MarkerFrame> frames = YubiFrames();
  MarkerRecording rec;
  rec.frames = frames;

  // yubi's CSV: as ReadMarkersCsv reads it, whatever the extension's case.
  const std::string csv = TempPath("csv", ".CSV");
  WriteMarkerRecording(csv, rec);
  const MarkerRecording from_csv = ReadMarkerRecording(csv);
  EXPECT_EQ(from_csv.format, "csv");
  EXPECT_EQ(from_csv.frame_rate, 0.0);
  ExpectSameFrames(frames, from_csv.frames, false);
  ExpectSameFrames(ReadMarkersCsv(csv), ReadMarkersFile(csv), false);

  // C3D: the labels, residuals and cameras kept, filled points as filled,
  // unlabelled points left out.
  const std::string c3d = TempPath("c3d", ".c3d");
  const MarkerWriteReport w = WriteMarkerRecording(c3d, rec);  // the CSV keeps no camera masks
  EXPECT_EQ(w.points_left_out, 10);
  EXPECT_EQ(w.frames, 50);
  const C3dFile raw = ReadC3d(c3d);
  EXPECT_EQ(raw.descriptions[0], "");  // the CSV has none
  EXPECT_EQ(raw.frame_rate, 240.0);
  const MarkerRecording from_c3d = ReadMarkerRecording(c3d);
  std::vector<MarkerFrame> labelled = frames;
  for (MarkerFrame& f : labelled)
    std::erase_if(f.points, [](auto& p) { return p.label == "unlabeled"; });
  ExpectSameFrames(labelled, from_c3d.frames, true);
  const double unit = std::fabs(raw.scale);
  int filled = 0;
  for (size_t i = 0; i < labelled.size(); ++i)
    for (const MarkerPoint& p : labelled[i].points) {
      const MarkerPoint* q = Find(from_c3d.frames[i], p.label);
      ASSERT_NE(q, nullptr);
      EXPECT_EQ(q->filled, p.filled);
      if (p.filled) {
        ++filled;
        EXPECT_EQ(q->source, PointSource::kPredicted);  // C3D keeps "not measured" only
        continue;
      }
      EXPECT_NEAR(q->residual_mm, p.residual_mm, unit / 2 + 1e-9);
      EXPECT_EQ(q->camera_mask, p.camera_mask);
      EXPECT_EQ(q->cameras, 3);
    }
  EXPECT_GT(filled, 0);

  const std::string trc = TempPath("trc", ".Trc");
  WriteMarkerRecording(trc, from_csv);
  ExpectSameFrames(labelled, ReadMarkersFile(trc), false);

  for (const std::string& p : {csv, c3d, trc}) fs::remove(p);
}

TEST(MarkerFiles, WhatCannotBeDoneIsSaid) {
  const std::string unknown = WriteText("x", ".json", "{}");
  ExpectError(unknown, {"'.json' is not known", ".csv, .c3d, .trc or .tsv"});
  fs::remove(unknown);

  MarkerRecording rec;
  rec.frames = YubiFrames();
  auto expect_write_error = [](const std::string& path, const MarkerRecording& r,
                               const std::string& fragment) {
    try {
      WriteMarkerRecording(path, r);
      ADD_FAILURE() << "no error for " << path;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  expect_write_error(TempPath("w", ".tsv"), rec, "cannot be written (.csv, .c3d or .trc)");
  MarkerRecording one = rec;
  one.frames.resize(1);
  expect_write_error(TempPath("w", ".c3d"), one, "frame rate is not known");
  one.frame_rate = 100;  // given: no estimate needed
  const std::string ok = TempPath("w", ".c3d");
  EXPECT_EQ(WriteMarkerRecording(ok, one).frame_rate, 100.0);
  fs::remove(ok);
  MarkerRecording only_unlabelled;
  only_unlabelled.frame_rate = 100;
  only_unlabelled.frames.push_back({0, 0, {{"unlabeled", {1, 2, 3}}}});
  expect_write_error(TempPath("w", ".trc"), only_unlabelled, "no labelled trajectories");
  MarkerRecording comma = one;
  comma.frames[0].points[0].label = "a,b";
  expect_write_error(TempPath("w", ".csv"), comma, "comma");
}

TEST(MarkerFiles, FrameRateFromTimestamps) {
  std::vector<MarkerFrame> f(3);
  for (int i = 0; i < 3; ++i) {
    f[static_cast<size_t>(i)].frame = 10 + 2 * i;  // every other frame kept
    f[static_cast<size_t>(i)].timestamp_ns = 5'000'000'000 + std::llround(2 * i * 1e9 / 120);
  }
  EXPECT_EQ(EstimateFrameRate(f), 120.0);
  f[2].timestamp_ns += 1'000'000;                                   // irregular: no snapping
  EXPECT_NEAR(EstimateFrameRate(f), 4 / (4 / 120.0 + 1e-3), 1e-4);  // 116.5 Hz
  f.resize(1);
  EXPECT_EQ(EstimateFrameRate(f), 0.0);
}

// A glove's labels, which name no J marker, go through the markers CSV, C3D and the evaluation as
// J1…J9 do: trajectories in natural order, descriptions kept from C3D to C3D, every label scored.
TEST(MarkerFiles, AnyMarkerSetsLabelsFlowThrough) {
  const std::vector<std::string> labels = {"RH10", "RH2", "RIndexTip", "RThumbTip"};
  std::vector<MarkerFrame> frames;
  std::vector<std::vector<TruthRow>> truth;
  std::vector<std::vector<TrackedPoint>> tracked;
  for (int i = 0; i < 20; ++i) {
    MarkerFrame f;
    f.frame = i;
    f.timestamp_ns = std::llround(i * 1e9 / 100);
    truth.emplace_back();
    tracked.emplace_back();
    for (size_t j = 0; j < labels.size(); ++j) {
      const Eigen::Vector3d p(40.0 * j, i * 0.5, 100.0);
      f.points.push_back({labels[j], p, 0.2, 3});
      truth.back().push_back({i, f.timestamp_ns, labels[j], p, {"a", "b"}});
      tracked.back().push_back({labels[j], p, 3, false});
    }
    // A stray object no label may take.
    truth.back().push_back({i, f.timestamp_ns, "S1", {0, 0, -50}, {"a", "b"}});
    tracked.back().push_back({"unlabeled", {0, 0, -50}, 2, false});
    frames.push_back(f);
  }
  EXPECT_EQ(TrajectoryLabels(frames),
            (std::vector<std::string>{"RH2", "RH10", "RIndexTip", "RThumbTip"}));
  MarkerRecording rec;
  rec.frames = frames;
  const std::string csv = TempPath("glove_labels", ".csv");
  WriteMarkerRecording(csv, rec);
  ExpectSameFrames(frames, ReadMarkersFile(csv), false);
  const std::string c3d = TempPath("glove_labels", ".c3d");
  EXPECT_EQ(WriteMarkerRecording(c3d, rec).points_left_out, 0);
  MarkerRecording back = ReadMarkerRecording(c3d);
  EXPECT_EQ(back.labels, TrajectoryLabels(frames));
  back.descriptions = {"second", "tenth", "index tip", "thumb tip"};
  const std::string c3d2 = TempPath("glove_labels2", ".c3d");
  WriteMarkerRecording(c3d2, back);
  EXPECT_EQ(ReadC3d(c3d2).descriptions, back.descriptions);
  EXPECT_EQ(ReadMarkerRecording(c3d2).frames.size(), frames.size());
  // Every true point but the stray is a marker; a swap of two labels is seen as wrong.
  const MarkerEvaluation right = EvaluateMarkers(tracked, truth);
  EXPECT_EQ(right.visible2, 20 * 4);
  EXPECT_DOUBLE_EQ(right.label_accuracy(), 1.0);
  EXPECT_EQ(right.strays_reconstructed, 20);
  EXPECT_EQ(right.strays_labelled, 0);
  std::swap(tracked[5][0].label, tracked[5][1].label);
  tracked[6][4].label = "RH2";  // the stray named
  const MarkerEvaluation wrong = EvaluateMarkers(tracked, truth);
  EXPECT_EQ(wrong.labelled_wrong, 2);
  EXPECT_EQ(wrong.strays_labelled, 1);
  // Only the labels named count as markers when they are given.
  EvaluationOptions only;
  only.markers = {"RIndexTip"};
  EXPECT_EQ(EvaluateMarkers(tracked, truth, only).visible2, 20);
  for (const auto& path : {csv, c3d, c3d2}) std::filesystem::remove(path);
}

}  // namespace
}  // namespace yubi
