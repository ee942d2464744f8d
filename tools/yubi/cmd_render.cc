// yubi render: draws the measured hand and the model's hand side by side (the paper's figures 2 and
// 5), as an mp4 video or a folder of PNG frames.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "model/features.h"
#include "model/model.h"
#include "tools/yubi/commands.h"
#include "tracking/marker_files.h"
#include "tracking/markers_csv.h"
#include "util/error.h"
#include "util/progress.h"

namespace yubi::tools {
namespace {

struct RenderArgs {
  std::string markers;
  std::string model;
  std::string out;
  std::string view = "palm";
  std::string size = "1280x720";
  double fps = 0;  // 0: from the markers' timestamps
  int every = 1;
};

// Marker indices (0 = J1) of the two chains, tip to wrist, as the paper draws them.
constexpr int kIndexChain[] = {0, 1, 2, 3, 5};  // J1-J2-J3-J4-J6
constexpr int kThumbChain[] = {8, 7, 6, 4, 5};  // J9-J8-J7-J5-J6

// BGR colours.
const cv::Scalar kBackground(255, 255, 255);
const cv::Scalar kText(30, 30, 30);
const cv::Scalar kLabelOutline(255, 255, 255);
const cv::Scalar kIndexColour(190, 110, 20);
const cv::Scalar kThumbColour(40, 40, 200);
const cv::Scalar kMeasuredJoint(40, 40, 40);
const cv::Scalar kEstimatedJoint(0, 140, 255);
const cv::Scalar kWarning(0, 0, 200);

bool EndsWithIgnoreCase(const std::string& s, const std::string& suffix) {
  if (s.size() < suffix.size()) return false;
  for (size_t i = 0; i < suffix.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(s[s.size() - suffix.size() + i])) != suffix[i])
      return false;
  }
  return true;
}

double ParseNumber(const std::string& text, const std::string& what) {
  size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (...) {
    used = 0;
  }
  if (used == 0 || used != text.size() || !std::isfinite(v))
    throw InputError(what + ": expected a number, got '" + text + "'");
  return v;
}

// Orthographic view of the world: view_from_world's rows are the image's right, up and toward-the-
// viewer directions. Either from `--view az,el` (the camera at azimuth `az` around the world's Y
// axis, 0: on +Z looking toward −Z, X to the right, and elevation `el` above the XZ plane) or, by
// default, along the hand's mean palm normal (see PalmView).
struct View {
  Eigen::Matrix3d view_from_world = Eigen::Matrix3d::Identity();
  Eigen::Vector2d center = Eigen::Vector2d::Zero();  // view-plane centre of the data, mm
  double scale = 1.0;                                // px per mm
};

Eigen::Matrix3d AzElView(double az_deg, double el_deg) {
  const double d2r = M_PI / 180.0;
  return (Eigen::AngleAxisd(el_deg * d2r, Eigen::Vector3d::UnitX()) *
          Eigen::AngleAxisd(-az_deg * d2r, Eigen::Vector3d::UnitY()))
      .toRotationMatrix();
}

// The view onto the hand's palm plane: looking along the mean normal of the J4-J5-J6 plane (the
// hand frame's z axis, model/features.h; for a right hand from the back of the hand), the mean
// wrist → index MP direction up. Both chains then lie across the image instead of on top of each
// other. False when too few frames have J4, J5, J6 or the hand turns so much that there is no
// usable mean.
bool PalmView(const std::vector<LabelledMarkers>& frames, Eigen::Matrix3d* view_from_world,
              Eigen::Vector3d* normal_out) {
  Eigen::Vector3d normal = Eigen::Vector3d::Zero(), up = Eigen::Vector3d::Zero();
  int64_t n = 0;
  for (const LabelledMarkers& m : frames) {
    Eigen::Isometry3d model_from_world;
    if (!ComputeModelFromWorld(ModelFrame::kHand, m, &model_from_world, nullptr)) continue;
    // Rows of model_from_world's rotation are the hand axes in world coordinates.
    up += model_from_world.linear().row(0).transpose();
    normal += model_from_world.linear().row(2).transpose();
    ++n;
  }
  if (n == 0 || normal.norm() < 0.3 * static_cast<double>(n)) return false;
  normal.normalize();
  up -= up.dot(normal) * normal;
  if (up.norm() < 0.1 * static_cast<double>(n)) return false;
  up.normalize();
  // Right, so that (right, up, toward the viewer) is right-handed and the image is not mirrored.
  view_from_world->row(0) = up.cross(normal).transpose();
  view_from_world->row(1) = up.transpose();
  view_from_world->row(2) = normal.transpose();
  *normal_out = normal;
  return true;
}

// Where a world point lands in a drawing area: the view's centre maps to the area's centre.
cv::Point ToPixel(const View& v, const Eigen::Vector3d& p, const cv::Rect& area) {
  const Eigen::Vector3d q = v.view_from_world * p;
  const double u = area.x + area.width / 2.0 + v.scale * (q.x() - v.center.x());
  const double w = area.y + area.height / 2.0 - v.scale * (q.y() - v.center.y());
  return cv::Point(static_cast<int>(std::lround(u)), static_cast<int>(std::lround(w)));
}

// One hand to draw: positions of J1..J9 (index 0 = J1) and which ones exist / are estimated.
struct HandPose {
  std::array<Eigen::Vector3d, kNumJoints> pos;
  std::bitset<kNumJoints> valid;
  std::bitset<kNumJoints> estimated;
};

void DrawChain(cv::Mat& img, const View& v, const cv::Rect& area, const HandPose& h,
               const int (&chain)[5], const cv::Scalar& colour) {
  for (int i = 0; i + 1 < 5; ++i) {
    const int a = chain[i], b = chain[i + 1];
    if (!h.valid.test(a) || !h.valid.test(b)) continue;
    cv::line(img, ToPixel(v, h.pos[a], area), ToPixel(v, h.pos[b], area), colour, 3, cv::LINE_AA);
  }
}

// Draws text with a white outline, so it stays readable over lines and dots.
void PutOutlinedText(cv::Mat& img, const std::string& text, cv::Point origin, double font_scale,
                     const cv::Scalar& colour) {
  cv::putText(img, text, origin, cv::FONT_HERSHEY_SIMPLEX, font_scale, kLabelOutline, 4,
              cv::LINE_AA);
  cv::putText(img, text, origin, cv::FONT_HERSHEY_SIMPLEX, font_scale, colour, 1, cv::LINE_AA);
}

// Places each joint's label beside its dot, away from the joint's own segments and clear of the
// dots and of the labels already placed (at a pinch J1 and J9 meet and their labels would collide).
void DrawLabels(cv::Mat& img, const View& v, const cv::Rect& area, const cv::Rect& bounds,
                const HandPose& h) {
  constexpr double kFont = 0.45;
  constexpr int kDot = 6;
  std::array<cv::Point, kNumJoints> px;
  std::vector<cv::Rect> occupied;
  for (int j = 0; j < kNumJoints; ++j) {
    if (!h.valid.test(j)) continue;
    px[j] = ToPixel(v, h.pos[j], area);
    occupied.emplace_back(px[j].x - kDot, px[j].y - kDot, 2 * kDot + 1, 2 * kDot + 1);
  }
  for (int j = 0; j < kNumJoints; ++j) {
    if (!h.valid.test(j)) continue;
    // The directions (image, y down) of the joint's segments.
    Eigen::Vector2d away = Eigen::Vector2d::Zero(), along = Eigen::Vector2d::Zero();
    for (const auto* chain : {&kIndexChain, &kThumbChain}) {
      for (int i = 0; i < 5; ++i) {
        if ((*chain)[i] != j) continue;
        for (int k : {i - 1, i + 1}) {
          if (k < 0 || k >= 5 || !h.valid.test((*chain)[k])) continue;
          const cv::Point d = px[(*chain)[k]] - px[j];
          const Eigen::Vector2d u(d.x, d.y);
          if (u.norm() < 1.0) continue;
          away -= u.normalized();
          along = u.normalized();
        }
      }
    }
    // A joint in the middle of a straight chain: beside it; a lone joint: up and to the right.
    if (away.norm() < 0.3)
      away = along.norm() > 0 ? Eigen::Vector2d(-along.y(), along.x()) : Eigen::Vector2d(1, -1);
    away.normalize();
    const std::string text = JointLabel(j);
    int baseline = 0;
    const cv::Size ts = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, kFont, 1, &baseline);
    cv::Rect best;
    bool found = false;
    // Candidates: the preferred direction, then turned by ±30°, ±60°, ... up to 180°.
    for (int step = 0; step <= 12 && !found; ++step) {
      const double turn = (step % 2 == 1 ? 1 : -1) * ((step + 1) / 2) * M_PI / 6;
      const Eigen::Vector2d d(std::cos(turn) * away.x() - std::sin(turn) * away.y(),
                              std::sin(turn) * away.x() + std::cos(turn) * away.y());
      // The label's centre, far enough along d that the box clears the dot.
      const double reach =
          kDot + 4 + 0.5 * (std::abs(d.x()) * ts.width + std::abs(d.y()) * (ts.height + baseline));
      const cv::Point c(px[j].x + static_cast<int>(std::lround(reach * d.x())),
                        px[j].y + static_cast<int>(std::lround(reach * d.y())));
      const cv::Rect box(c.x - ts.width / 2, c.y - (ts.height + baseline) / 2, ts.width,
                         ts.height + baseline);
      if (step == 0) best = box;
      bool clear = (box & bounds) == box;
      for (const cv::Rect& o : occupied) clear = clear && (box & o).area() == 0;
      if (clear) {
        best = box;
        found = true;
      }
    }
    occupied.push_back(best);
    PutOutlinedText(img, text, cv::Point(best.x, best.y + ts.height), kFont, kText);
  }
}

void DrawHand(cv::Mat& img, const View& v, const cv::Rect& area, const cv::Rect& label_bounds,
              const HandPose& h) {
  DrawChain(img, v, area, h, kIndexChain, kIndexColour);
  DrawChain(img, v, area, h, kThumbChain, kThumbColour);
  for (int j = 0; j < kNumJoints; ++j) {
    if (!h.valid.test(j)) continue;
    const cv::Point p = ToPixel(v, h.pos[j], area);
    cv::circle(img, p, 6, h.estimated.test(j) ? kEstimatedJoint : kMeasuredJoint, cv::FILLED,
               cv::LINE_AA);
  }
  DrawLabels(img, v, area, label_bounds, h);
}

// A small legend in the footer: what the dot colours mean.
void DrawLegend(cv::Mat& img, cv::Point right_end, bool with_model) {
  struct Item {
    cv::Scalar colour;
    const char* text;
    bool line;  // a chain's colour (a line), not a joint's (a dot)
  };
  std::vector<Item> items = {{kMeasuredJoint, "measured", false}};
  if (with_model) items.push_back({kEstimatedJoint, "model estimate", false});
  items.push_back({kIndexColour, "index", true});
  items.push_back({kThumbColour, "thumb", true});
  // Right-aligned: measure first.
  int width = 0;
  std::vector<int> widths;
  for (const Item& it : items) {
    int baseline = 0;
    widths.push_back(cv::getTextSize(it.text, cv::FONT_HERSHEY_SIMPLEX, 0.45, 1, &baseline).width);
    width += 14 + widths.back() + 16;
  }
  int x = right_end.x - width;
  for (size_t i = 0; i < items.size(); ++i) {
    if (items[i].line) {
      cv::line(img, cv::Point(x, right_end.y - 5), cv::Point(x + 10, right_end.y - 5),
               items[i].colour, 3, cv::LINE_AA);
    } else {
      cv::circle(img, cv::Point(x + 5, right_end.y - 5), 5, items[i].colour, cv::FILLED,
                 cv::LINE_AA);
    }
    cv::putText(img, items[i].text, cv::Point(x + 14, right_end.y), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                kText, 1, cv::LINE_AA);
    x += 14 + widths[i] + 16;
  }
}

// The world axes as seen from the view, in the panel's lower-right corner.
void DrawAxes(cv::Mat& img, const View& v, const cv::Rect& area) {
  const cv::Point o(area.x + area.width - 50, area.y + area.height - 50);
  const char* names[3] = {"X", "Y", "Z"};
  const cv::Scalar colours[3] = {cv::Scalar(0, 0, 220), cv::Scalar(0, 160, 0),
                                 cv::Scalar(220, 0, 0)};
  for (int a = 0; a < 3; ++a) {
    const Eigen::Vector3d d = v.view_from_world.col(a);
    const cv::Point tip = o + cv::Point(static_cast<int>(std::lround(25 * d.x())),
                                        static_cast<int>(std::lround(-25 * d.y())));
    cv::line(img, o, tip, colours[a], 2, cv::LINE_AA);
    cv::putText(img, names[a], tip + cv::Point(3, 3), cv::FONT_HERSHEY_SIMPLEX, 0.4, colours[a], 1,
                cv::LINE_AA);
  }
}

void DrawTitle(cv::Mat& img, const cv::Rect& panel, const std::string& title) {
  int baseline = 0;
  const cv::Size ts = cv::getTextSize(title, cv::FONT_HERSHEY_SIMPLEX, 0.7, 2, &baseline);
  cv::putText(img, title, cv::Point(panel.x + (panel.width - ts.width) / 2, panel.y + 30),
              cv::FONT_HERSHEY_SIMPLEX, 0.7, kText, 2, cv::LINE_AA);
}

// Median frame interval → frames per second; 30 when the timestamps say nothing.
double FpsFromTimestamps(const std::vector<MarkerFrame>& frames) {
  std::vector<double> dt;
  for (size_t i = 1; i < frames.size(); ++i) {
    const int64_t d = frames[i].timestamp_ns - frames[i - 1].timestamp_ns;
    const int64_t df = frames[i].frame - frames[i - 1].frame;
    if (d > 0 && df > 0) dt.push_back(static_cast<double>(d) / static_cast<double>(df));
  }
  if (dt.empty()) return 30.0;
  std::nth_element(dt.begin(), dt.begin() + dt.size() / 2, dt.end());
  const double fps = 1e9 / dt[dt.size() / 2];
  return std::clamp(fps, 1.0, 1000.0);
}

void RunRender(const RenderArgs& args) {
  // Arguments.
  const bool palm_view = args.view == "palm";
  double az = 30, el = 65;  // without a usable palm normal: well above the hand
  if (!palm_view) {
    const size_t comma = args.view.find(',');
    if (comma == std::string::npos)
      throw InputError("--view: expected palm or az,el in degrees (e.g. 30,65), got '" + args.view +
                       "'");
    az = ParseNumber(args.view.substr(0, comma), "--view azimuth");
    el = ParseNumber(args.view.substr(comma + 1), "--view elevation");
    if (el < -90 || el > 90) throw InputError("--view: elevation must be in [-90, 90] degrees");
  }
  const size_t x = args.size.find('x');
  if (x == std::string::npos)
    throw InputError("--size: expected WxH in pixels (e.g. 1280x720), got '" + args.size + "'");
  const double wd = ParseNumber(args.size.substr(0, x), "--size width");
  const double hd = ParseNumber(args.size.substr(x + 1), "--size height");
  if (wd != std::floor(wd) || hd != std::floor(hd) || wd < 128 || hd < 128 || wd > 7680 ||
      hd > 4320)
    throw InputError(
        "--size: width and height must be whole numbers of pixels, 128x128 to "
        "7680x4320, got '" +
        args.size + "'");
  const int width = static_cast<int>(wd), height = static_cast<int>(hd);
  if (args.every < 1) throw InputError("--every: must be at least 1");
  if (args.fps < 0 || args.fps > 1000) throw InputError("--fps: must be in (0, 1000] frames/s");
  if (args.out.empty()) throw InputError("--out: give a .mp4 file or a folder for PNG frames");
  const bool video = EndsWithIgnoreCase(args.out, ".mp4");
  for (const char* ext : {".avi", ".mkv", ".mov", ".png", ".jpg", ".gif"}) {
    if (EndsWithIgnoreCase(args.out, ext))
      throw InputError("--out: '" + args.out + "': give a .mp4 file or a folder for PNG frames");
  }
  if (video && (width % 2 != 0 || height % 2 != 0))
    throw InputError("--size: an mp4 video needs an even width and height");

  const std::vector<MarkerFrame> frames = ReadMarkersFile(args.markers);
  if (frames.empty()) throw InputError(args.markers + ": no frames to draw");
  std::optional<RegressionModel> model;
  if (!args.model.empty()) model = RegressionModel::Load(args.model);

  // The view: fixed for the whole session (fitted to all measured markers), so motion shows.
  std::vector<LabelledMarkers> labelled;
  labelled.reserve(frames.size());
  for (const MarkerFrame& f : frames) labelled.push_back(ToLabelled(f));
  View view;
  std::string view_text;
  Eigen::Vector3d normal;
  if (palm_view && PalmView(labelled, &view.view_from_world, &normal)) {
    char buf[128];
    std::snprintf(buf, sizeof(buf), "along the mean palm normal (%.2f, %.2f, %.2f)", normal.x(),
                  normal.y(), normal.z());
    view_text = buf;
  } else {
    view.view_from_world = AzElView(az, el);
    char buf[128];
    std::snprintf(buf, sizeof(buf), "azimuth %g, elevation %g deg%s", az, el,
                  palm_view ? " (no usable palm normal: too few frames with J4, J5, J6)" : "");
    view_text = buf;
  }
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  for (const LabelledMarkers& m : labelled) {
    for (int j = 0; j < kNumJoints; ++j) {
      if (!m.Has(j)) continue;
      const Eigen::Vector2d q = (view.view_from_world * m.pos[j]).head<2>();
      lo = lo.cwiseMin(q);
      hi = hi.cwiseMax(q);
    }
  }
  if (!std::isfinite(lo.x()))
    throw InputError(args.markers + ": no labelled markers (J1..J9) to draw");
  const int panels = model ? 2 : 1;
  const int panel_w = width / panels;
  // The title strip holds the panel's title and one line of notes below it. The hand is fitted into
  // area0, inset so that labels beside the outermost joints stay clear of the title and of the
  // footer with the legend; labels may use the whole of labels0.
  const int title_h = 62, footer_h = 30, margin = 30, label_pad = 22;
  const cv::Rect area0(margin, title_h + label_pad, panel_w - 2 * margin,
                       height - title_h - footer_h - 2 * label_pad);
  const cv::Rect labels0(margin / 2, title_h, panel_w - margin, height - title_h - footer_h);
  const Eigen::Vector2d extent = (hi - lo).cwiseMax(Eigen::Vector2d::Constant(1.0));  // mm
  view.center = (lo + hi) / 2;
  view.scale = std::min(area0.width / extent.x(), area0.height / extent.y());

  double fps = args.fps > 0 ? args.fps : FpsFromTimestamps(frames) / args.every;
  fps = std::max(fps, 1.0);

  // The output.
  cv::VideoWriter writer;
  if (video) {
    const auto parent = std::filesystem::path(args.out).parent_path();
    if (!parent.empty() && !std::filesystem::is_directory(parent))
      throw InputError("--out: folder " + parent.string() + " does not exist");
    writer.open(args.out, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps, cv::Size(width, height),
                true);
    if (!writer.isOpened())
      throw std::runtime_error(args.out +
                               ": cannot open an mp4v video writer (is OpenCV built "
                               "with an mp4 encoder?); give a folder to write PNG frames instead");
  } else {
    std::error_code ec;
    if (std::filesystem::exists(args.out, ec) && !std::filesystem::is_directory(args.out, ec))
      throw InputError("--out: " + args.out + " exists and is not a folder");
    std::filesystem::create_directories(args.out, ec);
    if (ec) throw InputError("--out: cannot create folder " + args.out + ": " + ec.message());
  }

  const std::string model_title =
      model ? "model (" + std::filesystem::path(args.model).filename().string() + ")" : "";
  // Markers that define the model's frame are its inputs, drawn as measured (hand: J4, J5).
  const std::bitset<kNumOutputJoints> frame_outputs =
      model ? FrameMarkerOutputs(model->frame) : std::bitset<kNumOutputJoints>();
  int64_t no_estimate = 0;
  std::map<std::string, int64_t> no_estimate_reasons;
  cv::Mat img(height, width, CV_8UC3);
  JointEstimate est;
  const int64_t total = (static_cast<int64_t>(frames.size()) + args.every - 1) / args.every;
  Progress progress("render", total);
  int64_t written = 0;
  for (size_t i = 0; i < frames.size(); i += static_cast<size_t>(args.every)) {
    const LabelledMarkers& m = labelled[i];
    img.setTo(kBackground);

    HandPose measured;
    measured.pos = m.pos;
    measured.valid = m.valid;
    const cv::Rect left(0, 0, panel_w, height);
    DrawTitle(img, left, "measured");
    DrawHand(img, view, area0, labels0, measured);
    DrawAxes(img, view, left);

    if (model) {
      const cv::Rect right(panel_w, 0, panel_w, height);
      const cv::Rect area1 = area0 + cv::Point(panel_w, 0);
      const cv::Rect labels1 = labels0 + cv::Point(panel_w, 0);
      cv::line(img, cv::Point(panel_w, 0), cv::Point(panel_w, height), cv::Scalar(200, 200, 200),
               1);
      DrawTitle(img, right, model_title);
      // The model's hand: measured J1, J6 and J9 (its inputs and the wrist), estimated J2..J8;
      // in the hand frame J4 and J5 measured too, since they define the frame.
      HandPose h;
      h.pos = m.pos;
      for (int j : {0, 5, 8}) h.valid.set(j, m.Has(j));
      for (int s = 0; s < kNumOutputJoints; ++s)
        if (frame_outputs.test(s)) h.valid.set(kOutputJoints[s] - 1, m.Has(kOutputJoints[s] - 1));
      model->Apply(m, &est);
      if (est.ok) {
        for (int s = 0; s < kNumOutputJoints; ++s) {
          if (frame_outputs.test(s)) continue;
          const int j = kOutputJoints[s] - 1;
          h.pos[j] = est.joints[s];
          h.valid.set(j);
          h.estimated.set(j);
        }
      }
      if (!est.ok) {
        ++no_estimate;
        ++no_estimate_reasons[est.reason];
        PutOutlinedText(img, std::string("no estimate: ") + est.reason,
                        cv::Point(right.x + margin, title_h - 8), 0.5, kWarning);
      } else if (frame_outputs.any()) {
        const std::string note = "J4, J5 measured: they define the hand frame";
        int baseline = 0;
        const cv::Size ts = cv::getTextSize(note, cv::FONT_HERSHEY_SIMPLEX, 0.45, 1, &baseline);
        PutOutlinedText(img, note, cv::Point(right.x + (right.width - ts.width) / 2, title_h - 8),
                        0.45, kText);
      }
      DrawHand(img, view, area1, labels1, h);
      DrawAxes(img, view, right);
    }

    char footer[128];
    std::snprintf(footer, sizeof(footer), "frame %lld   t = %.3f s",
                  static_cast<long long>(frames[i].frame),
                  static_cast<double>(frames[i].timestamp_ns - frames[0].timestamp_ns) * 1e-9);
    cv::putText(img, footer, cv::Point(margin, height - 10), cv::FONT_HERSHEY_SIMPLEX, 0.5, kText,
                1, cv::LINE_AA);
    DrawLegend(img, cv::Point(width - margin, height - 10), model.has_value());

    if (video) {
      writer.write(img);
    } else {
      char name[64];
      std::snprintf(name, sizeof(name), "frame_%06lld.png",
                    static_cast<long long>(frames[i].frame));
      const std::string path = (std::filesystem::path(args.out) / name).string();
      if (!cv::imwrite(path, img)) throw InputError(path + ": cannot be written");
    }
    ++written;
    progress.Update(written);
  }
  progress.Finish();
  if (video) writer.release();
  std::printf("wrote %lld frames (%.3g fps) to %s; view %s\n", static_cast<long long>(written), fps,
              args.out.c_str(), view_text.c_str());
  if (model) {
    if (no_estimate == 0) {
      std::printf("the model gave an estimate in every frame\n");
    } else {
      // Most frequent reason first.
      std::vector<std::pair<int64_t, std::string>> reasons;
      for (const auto& [why, n] : no_estimate_reasons) reasons.emplace_back(n, why);
      std::sort(reasons.begin(), reasons.end(),
                [](const auto& a, const auto& b) { return a.first > b.first; });
      std::string detail;
      for (const auto& [n, why] : reasons)
        detail += (detail.empty() ? "" : "; ") + why + " in " + std::to_string(n);
      std::printf(
          "%lld of %lld frames had no model estimate (drawn without the model's joints): "
          "%s\n",
          static_cast<long long>(no_estimate), static_cast<long long>(written), detail.c_str());
    }
  }
}

}  // namespace

void AddRenderCommand(CLI::App& app) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* cmd = app.add_subcommand(
      "render",
      "Draw the measured hand (left) and the model's hand (right) from one viewpoint, as the "
      "paper's figures 2 and 5, into an mp4 video or a folder of PNG frames");
  cmd->add_option("--markers", args->markers, "markers file: yubi's CSV, .c3d, .trc or .tsv")
      ->required();
  cmd->add_option("--model", args->model,
                  "model YAML; its J2, J3, J4, J5, J7, J8 are drawn with the measured J1, J6, J9. "
                  "Without it only the measured hand is drawn");
  cmd->add_option("--out", args->out, "F.mp4 (mp4v video) or a folder for frame_NNNNNN.png")
      ->required();
  cmd->add_option("--view", args->view,
                  "orthographic viewpoint: palm (from the back of the hand, along the mean normal "
                  "of the J4-J5-J6 plane, wrist at the bottom; az 30, el 65 when J4, J5, J6 are "
                  "missing) or az,el in degrees: azimuth about the vertical Y axis (0: from +Z, X "
                  "to the right), elevation above the XZ plane")
      ->capture_default_str();
  cmd->add_option("--fps", args->fps,
                  "video frame rate (default: the markers' rate divided by --every, so the video "
                  "plays in real time)");
  cmd->add_option("--size", args->size, "image size WxH in pixels (both panels together)")
      ->capture_default_str();
  cmd->add_option("--every", args->every, "draw every Nth frame")->capture_default_str();
  cmd->callback([args] { RunRender(*args); });
}

}  // namespace yubi::tools
