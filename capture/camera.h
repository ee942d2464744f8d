#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "capture/frame.h"

namespace yubi {

// A camera's life (libcamera-style): every call checks the state and fails with a message in the
// wrong one, never asserts.
//   closed --Open--> open --Configure--> configured --Start--> streaming --Stop--> stopped
//   stopped --Start--> streaming;  any --Close--> closed
//   streaming --(device gone / control lost)--> lost --Reopen--> configured (when it is back)
enum class CameraState { kClosed, kOpen, kConfigured, kStreaming, kStopped, kLost };
const char* CameraStateName(CameraState s);

// The result of a call: ok, or a message naming the camera and what went wrong.
struct Status {
  bool ok = true;
  std::string message;
  static Status Ok() { return {}; }
  static Status Error(std::string m) { return {false, std::move(m)}; }
  explicit operator bool() const { return ok; }
};

enum class TriggerMode { kFreeRun, kSoftware, kHardware };

// What a session asks of a camera; each backend takes what it can and reports what it could not.
struct CameraSettings {
  int width = 0;           // 0: the device's default / full sensor
  int height = 0;
  int offset_x = 0;        // region of interest
  int offset_y = 0;
  PixelFormat format = PixelFormat::kMono8;
  double fps = 0;          // 0: as fast as the device goes (or the trigger)
  double exposure_us = 0;  // 0: leave as it is
  double gain_db = -1;     // <0: leave as it is
  TriggerMode trigger = TriggerMode::kFreeRun;
  std::string trigger_line = "Line0";  // hardware trigger input
  int packet_size = 0;     // GigE Vision stream packet size, bytes (0: negotiated/default)
  int buffer_count = 8;    // buffers in the pool, allocated at Configure
  int mono16_shift = 8;    // Mono16 → Mono8: value >> shift
};

// The outcome of waiting for a frame.
enum class GrabStatus {
  kFrame,       // a complete frame is in *frame
  kTimeout,     // nothing arrived in time
  kIncomplete,  // a frame arrived damaged (lost packets, short buffer) and was dropped; counted
  kLost,        // the device went away; state is now kLost
  kStopped,     // the camera is not streaming
  kEnd,         // a finite source (playback) has no more frames
};

// One camera behind one interface. Grab() is called from that camera's acquisition thread only; the
// frame it returns stays valid until the next Grab() or Stop(). Other calls come from the thread that
// owns the camera, never concurrently with each other.
class Camera {
 public:
  virtual ~Camera() = default;

  virtual Status Open() = 0;
  // Negotiates the settings with the device and allocates the buffer pool.
  virtual Status Configure(const CameraSettings& settings) = 0;
  virtual Status Start() = 0;
  virtual GrabStatus Grab(int timeout_ms, Frame* frame) = 0;
  virtual Status Stop() = 0;
  virtual void Close() = 0;
  // After kLost: tries to open and configure the device again with the last settings; the caller
  // then Start()s it. Fails (and stays lost) while the device is still away.
  virtual Status Reopen() { return Status::Error(name() + ": cannot be reopened"); }
  // For software trigger: fires one exposure.
  virtual Status Trigger() { return Status::Error(name() + ": has no software trigger"); }

  CameraState state() const { return state_; }
  const std::string& name() const { return name_; }
  // What the device actually delivers after Configure (size, format, rate).
  const CameraSettings& actual() const { return actual_; }
  // The index this camera has in the session (put into Frame::camera).
  int index() const { return index_; }
  void set_index(int i) { index_ = i; }

 protected:
  explicit Camera(std::string name) : name_(std::move(name)) {}
  // Checks that the camera is in one of the given states; the error names the call and the state.
  Status Require(const char* call, std::initializer_list<CameraState> states) const;

  CameraState state_ = CameraState::kClosed;
  std::string name_;
  CameraSettings actual_;
  int index_ = 0;
};

// Converts a frame of any supported format to Mono8 (dst: width×height, stride = width). Returns
// false for a buffer too short for its format and size, or an MJPEG that does not decode.
bool ConvertToMono8(PixelFormat format, const uint8_t* src, size_t src_bytes, int width, int height,
                    int src_stride, int mono16_shift, uint8_t* dst);

}  // namespace yubi
