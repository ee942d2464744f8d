#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "calibration/rig.h"
#include "sim/motion.h"
#include "util/yaml.h"

namespace yubi {

// How the synthetic cameras see: a dark background with sensor noise, markers as bright
// anti-aliased discs of the projected sphere's size, optional stray reflections and dropped frames.
struct RenderOptions {
  double background = 8;             // grey level of the dark background
  double noise_sigma = 2.0;          // sensor noise, grey levels (Gaussian); 0 turns noise off
  double marker_peak = 220;          // grey level added at a marker's centre
  double blur_px = 0.6;              // optics blur (Gaussian sigma, px) that softens the edge
  bool occlusion = true;             // fingers hide markers behind them
  int static_strays_per_camera = 0;  // fixed reflections in each camera's image
  double drop_probability = 0;       // chance that a camera drops a frame
  // Blobs like a real camera's (off by default): light beyond what the sensor holds (saturated
  // cores), a blooming halo around each marker, a sloped background, and markers or LEDs that are
  // not round. Each marker keeps its own shape in a camera; each camera its own slope.
  struct RealBlobs {
    bool on = false;
    double gain = 2.0;           // marker light × this: cores above 255 saturate
    double halo = 0.15;          // halo height, as a fraction of the marker's light
    double halo_sigma_px = 3.0;  // how far the halo reaches beyond the marker's edge (Gaussian σ)
    double slope = 0.01;         // background grey levels per pixel, in a direction per camera
    double max_aspect = 1.3;     // major/minor axis of a marker's image, at most
  } real;

  std::string Check() const;  // names the first bad field, or "" (util/check.h)
};

// The look of one real-camera blob (see RenderOptions::RealBlobs).
struct BlobLook {
  double aspect = 1;      // major / minor axis (the area stays the disc's)
  double angle = 0;       // of the major axis, radians from +x
  double halo = 0;        // halo height, as a fraction of the blob's light
  double halo_sigma = 3;  // px beyond the edge
};

struct SimOptions {
  MotionOptions motion;
  RenderOptions render;
  // Free-running cameras: camera name → when it exposes after the frame's nominal time (ms, in
  // [0, one frame period)). Cameras not named expose at the nominal time.
  std::map<std::string, double> time_offsets_ms;
  // The hand markers the subject wears (labels J1…J9); empty: all nine. A marker not worn is never
  // seen by any camera, but stays in the ground truth (with no cameras), where the joint is.
  std::vector<std::string> markers_worn;
  // Whether the marker of this scene label is worn (props and strays always are).
  bool Worn(const std::string& label) const;
  // Reads a `synthetic:` section; every key optional. Relative subject paths resolve against the
  // file. Throws InputError naming file, line and key.
  static SimOptions FromYaml(const YamlNode& node);
};

// What one camera sees of one scene marker.
struct MarkerView {
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();  // projection of the sphere's centre (distorted px)
  double radius_px = 0;                          // radius of the drawn disc
  bool visible = false;                          // drawn: in front, inside the image, not hidden
};

// The ground truth of one frame set.
struct FrameTruth {
  int64_t frame = 0;
  int64_t timestamp_ns = 0;  // the frame's nominal time; `scene` is at it
  Scene scene;
  std::vector<int64_t> camera_timestamp_ns;    // [camera] when each camera exposed the frame
  std::vector<std::vector<MarkerView>> views;  // [camera][scene marker], each at its camera's time
  std::vector<bool> dropped;                   // [camera]
  // The cameras that see marker m (dropped cameras excluded).
  std::vector<std::string> VisibleCameras(size_t m, const Rig& rig) const;
};

// A seeded, repeatable synthetic world: a motion seen by every camera of a rig. Const methods are
// thread-safe, so each camera can render on its own thread.
class SyntheticWorld {
 public:
  SyntheticWorld(Rig rig, SimOptions options, double fps);

  // With only_camera >= 0 only that camera's views are computed (a camera thread's need). A camera
  // with a time offset sees the motion at its own exposure time.
  FrameTruth Truth(int64_t frame, int only_camera = -1) const;
  // The truth of an arbitrary scene at a frame: what each camera sees of it (the scene holds still,
  // so time offsets do not change the views).
  FrameTruth TruthOf(int64_t frame, Scene scene, int only_camera = -1) const;
  // When camera `cam` exposes `frame` (ns since frame 0's nominal time).
  int64_t CameraTimeNs(int cam, int64_t frame) const;
  int64_t time_offset_ns(int cam) const { return offset_ns_[cam]; }
  // Draws camera `cam`'s image of the frame into out (height rows of `stride` bytes). A dropped
  // frame is drawn too (the caller decides not to deliver it).
  void Render(int cam, const FrameTruth& truth, uint8_t* out, int stride) const;

  const Rig& rig() const { return rig_; }
  const SimOptions& options() const { return options_; }
  double fps() const { return fps_; }
  const Motion& motion() const { return *motion_; }

 private:
  struct Spot {
    Eigen::Vector2d uv;
    double radius_px, peak;
  };
  Rig rig_;
  SimOptions options_;
  double fps_;
  std::unique_ptr<Motion> motion_;
  std::vector<uint8_t> noise_bank_;               // background + noise, twice the largest image
  size_t bank_frame_ = 0;                         // pixels of the largest image
  std::vector<std::vector<Spot>> static_strays_;  // [camera]
  std::vector<int64_t> offset_ns_;                // [camera] exposure time offset
  bool any_offset_ = false;

  void ComputeViews(size_t cam, const Scene& scene, std::vector<MarkerView>* views) const;
};

// Adds a marker disc (centre uv, radius, peak grey level, edge blur sigma) to an 8-bit image,
// saturating at 255. Exposed for tests and the detector's benchmarks.
void DrawMarkerDisc(uint8_t* img, int width, int height, int stride, const Eigen::Vector2d& uv,
                    double radius_px, double peak, double blur_px);
// The same marker as a real camera shows it: an ellipse of the disc's area, its light `peak` (may
// exceed 255: the core saturates), and a halo. Its light is centred on uv whatever its look.
void DrawMarkerBlob(uint8_t* img, int width, int height, int stride, const Eigen::Vector2d& uv,
                    double radius_px, double peak, double blur_px, const BlobLook& look);
// Adds a plane to the image's grey levels: `slope` per pixel along `angle`, zero at the centre.
void AddSlope(uint8_t* img, int width, int height, int stride, double slope, double angle);

}  // namespace yubi
