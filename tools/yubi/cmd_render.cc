// yubi render: draws the measured hand and the model's hand side by side (the paper's figures 2 and
// 5), as an mp4 video or a folder of PNG frames.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "model/model.h"
#include "tools/yubi/commands.h"
#include "tracking/markers_csv.h"
#include "util/error.h"
#include "util/progress.h"

namespace yubi::tools {
namespace {

struct RenderArgs {
  std::string markers;
  std::string model;
  std::string out;
  std::string view = "30,20";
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

// Orthographic view of the world (Y up): the camera sits at azimuth `az` around the Y axis (0: on
// +Z looking toward −Z, X to the right) and elevation `el` above the XZ plane, looking at the data.
struct View {
  Eigen::Matrix3d view_from_world = Eigen::Matrix3d::Identity();
  Eigen::Vector2d center = Eigen::Vector2d::Zero();  // view-plane centre of the data, mm
  double scale = 1.0;                                // px per mm
};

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

void DrawHand(cv::Mat& img, const View& v, const cv::Rect& area, const HandPose& h) {
  DrawChain(img, v, area, h, kIndexChain, kIndexColour);
  DrawChain(img, v, area, h, kThumbChain, kThumbColour);
  for (int j = 0; j < kNumJoints; ++j) {
    if (!h.valid.test(j)) continue;
    const cv::Point p = ToPixel(v, h.pos[j], area);
    cv::circle(img, p, 6, h.estimated.test(j) ? kEstimatedJoint : kMeasuredJoint, cv::FILLED,
               cv::LINE_AA);
    cv::putText(img, JointLabel(j), p + cv::Point(8, -6), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(120, 120, 120), 1, cv::LINE_AA);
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
  const size_t comma = args.view.find(',');
  if (comma == std::string::npos)
    throw InputError("--view: expected az,el in degrees (e.g. 30,20), got '" + args.view + "'");
  const double az = ParseNumber(args.view.substr(0, comma), "--view azimuth");
  const double el = ParseNumber(args.view.substr(comma + 1), "--view elevation");
  if (el < -90 || el > 90) throw InputError("--view: elevation must be in [-90, 90] degrees");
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

  const std::vector<MarkerFrame> frames = ReadMarkersCsv(args.markers);
  if (frames.empty()) throw InputError(args.markers + ": no frames to draw");
  std::optional<RegressionModel> model;
  if (!args.model.empty()) model = RegressionModel::Load(args.model);

  // The view: fixed for the whole session (fitted to all measured markers), so motion shows.
  View view;
  const double d2r = M_PI / 180.0;
  view.view_from_world = (Eigen::AngleAxisd(el * d2r, Eigen::Vector3d::UnitX()) *
                          Eigen::AngleAxisd(-az * d2r, Eigen::Vector3d::UnitY()))
                             .toRotationMatrix();
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  std::vector<LabelledMarkers> labelled;
  labelled.reserve(frames.size());
  for (const MarkerFrame& f : frames) {
    labelled.push_back(ToLabelled(f));
    const LabelledMarkers& m = labelled.back();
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
  const int title_h = 45, footer_h = 30, margin = 30;
  const cv::Rect area0(margin, title_h, panel_w - 2 * margin, height - title_h - footer_h);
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
    DrawHand(img, view, area0, measured);
    DrawAxes(img, view, left);

    if (model) {
      const cv::Rect right(panel_w, 0, panel_w, height);
      const cv::Rect area1 = area0 + cv::Point(panel_w, 0);
      cv::line(img, cv::Point(panel_w, 0), cv::Point(panel_w, height), cv::Scalar(200, 200, 200),
               1);
      DrawTitle(img, right, model_title);
      // The model's hand: measured J1, J6 and J9 (its inputs and the wrist), estimated J2..J8.
      HandPose h;
      h.pos = m.pos;
      for (int j : {0, 5, 8}) h.valid.set(j, m.Has(j));
      model->Apply(m, &est);
      if (est.ok) {
        for (int s = 0; s < kNumOutputJoints; ++s) {
          const int j = kOutputJoints[s] - 1;
          h.pos[j] = est.joints[s];
          h.valid.set(j);
          h.estimated.set(j);
        }
      } else {
        cv::putText(img, std::string("no estimate: ") + est.reason,
                    cv::Point(right.x + margin, title_h + 20), cv::FONT_HERSHEY_SIMPLEX, 0.5,
                    kWarning, 1, cv::LINE_AA);
      }
      DrawHand(img, view, area1, h);
      DrawAxes(img, view, right);
    }

    char footer[128];
    std::snprintf(footer, sizeof(footer), "frame %lld   t = %.3f s",
                  static_cast<long long>(frames[i].frame),
                  static_cast<double>(frames[i].timestamp_ns - frames[0].timestamp_ns) * 1e-9);
    cv::putText(img, footer, cv::Point(margin, height - 10), cv::FONT_HERSHEY_SIMPLEX, 0.5, kText,
                1, cv::LINE_AA);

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
  std::printf("wrote %lld frames (%.3g fps) to %s\n", static_cast<long long>(written), fps,
              args.out.c_str());
}

}  // namespace

void AddRenderCommand(CLI::App& app) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* cmd = app.add_subcommand(
      "render",
      "Draw the measured hand (left) and the model's hand (right) from one viewpoint, as the "
      "paper's figures 2 and 5, into an mp4 video or a folder of PNG frames");
  cmd->add_option("--markers", args->markers, "markers CSV (frame,timestamp_ns,label,x,y,z,...)")
      ->required();
  cmd->add_option("--model", args->model,
                  "model YAML; its J2, J3, J4, J5, J7, J8 are drawn with the measured J1, J6, J9. "
                  "Without it only the measured hand is drawn");
  cmd->add_option("--out", args->out, "F.mp4 (mp4v video) or a folder for frame_NNNNNN.png")
      ->required();
  cmd->add_option("--view", args->view,
                  "orthographic viewpoint az,el in degrees: azimuth about the vertical Y axis "
                  "(0: from +Z, X to the right), elevation above the XZ plane")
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
