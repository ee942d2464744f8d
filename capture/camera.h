#pragma once

#include <atomic>
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <string>
#include <vector>

#include "capture/frame.h"

namespace yubi {

// A camera's life. The table is kept by Camera itself (its public calls are not virtual): a call in
// a state the table does not list fails with "NAME: CALL not allowed while STATE", changes nothing
// and never reaches the backend; otherwise the backend's Do... runs and the camera moves on as the
// table says. Every backend (V4L2, Aravis, playback, synthetic) follows the same table.
//
//   call       allowed from                  success        failure
//   Open       closed                        open           closed
//   Configure  open, configured, stopped     configured     open (no usable pool)
//   Start      configured, stopped           streaming      unchanged
//   Grab       streaming                     streaming      see GrabStatus; kLost: lost
//   Trigger    streaming                     streaming      unchanged
//   Stop       streaming                     stopped        stopped (no more Grab; Close releases)
//              lost                          lost (ok: nothing streams; Reopen is the way back)
//   Reopen     lost                          configured     lost (the device is still away)
//   Close      any                           closed         -
//
// Grab outside streaming does not fail: it returns kStopped (kLost when lost). A backend that finds
// its device gone during any call marks the camera lost (MarkLost), which overrides the table's
// outcome: only Reopen and Close leave lost. Reopen opens and configures the device again with the
// settings of the last Configure that succeeded or was cut short by the loss (an error when there
// was none); the caller then Start()s it.
enum class CameraState { kClosed, kOpen, kConfigured, kStreaming, kStopped, kLost };
const char* CameraStateName(CameraState s);

// The result of a call: ok, or a message naming the camera and what went wrong. A result must
// be looked at: ignoring one is a compile warning (an error in CI).
struct [[nodiscard]] Status {
  bool ok = true;
  std::string message;
  static Status Ok() { return {}; }
  static Status Error(std::string m) { return {false, std::move(m)}; }
  explicit operator bool() const { return ok; }
};

enum class TriggerMode { kFreeRun, kSoftware, kHardware };

// What a session asks of a camera; each backend takes what it can and reports what it could not.
struct CameraSettings {
  int width = 0;  // 0: the device's default / full sensor
  int height = 0;
  int offset_x = 0;  // region of interest
  int offset_y = 0;
  PixelFormat format = PixelFormat::kMono8;
  double fps = 0;          // 0: as fast as the device goes (or the trigger)
  double exposure_us = 0;  // 0: leave as it is
  double gain_db = -1;     // <0: leave as it is
  TriggerMode trigger = TriggerMode::kFreeRun;
  std::string trigger_line = "Line0";  // hardware trigger input
  int packet_size = 0;   // GigE Vision stream packet size, bytes (0: negotiated/default)
  int buffer_count = 8;  // buffers in the pool, allocated at Configure
  int mono16_shift = 8;  // Mono16 → Mono8: value >> shift

  std::string Check() const;  // names the first bad field, or "" (util/check.h)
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
// frame it returns stays valid until the next Grab() or Stop(). Trigger() and state() may be called
// from another thread while Grab() runs; the other calls come from the thread that owns the camera,
// never concurrently with each other or with Grab().
class Camera {
 public:
  // A backend closes its device in its own destructor (Camera's cannot reach DoClose).
  virtual ~Camera() = default;
  Camera(const Camera&) = delete;
  Camera& operator=(const Camera&) = delete;

  Status Open();
  // Negotiates the settings with the device and allocates the buffer pool.
  Status Configure(const CameraSettings& settings);
  Status Start();
  GrabStatus Grab(int timeout_ms, Frame* frame);
  Status Stop();
  void Close();
  // After kLost: opens and configures the device again with the last settings; the caller then
  // Start()s it. Fails (and stays lost) while the device is still away.
  Status Reopen();
  // For software trigger: fires one exposure.
  Status Trigger();

  CameraState state() const { return state_.load(std::memory_order_acquire); }
  const std::string& name() const { return name_; }
  // What the device actually delivers after Configure (size, format, rate). Read it on the
  // thread that drives the camera (AcquisitionThread::actual() is the copy other threads read).
  const CameraSettings& actual() const { return actual_; }
  // Why a finite source ended before its end (a damaged recording), "" when it ran to its end.
  // Read after Grab returned kEnd, on the thread that drives the camera.
  const std::string& end_error() const { return end_error_; }
  // The index this camera has in the session (put into Frame::camera).
  int index() const { return index_; }
  void set_index(int i) { index_ = i; }

 protected:
  explicit Camera(std::string name) : name_(std::move(name)) {}

  // The backend's side of each call, run only in a state the table allows (state() is still the
  // state before the call while it runs). They report failure with a message naming the camera;
  // a device found gone is reported with MarkLost() as well.
  virtual Status DoOpen() = 0;
  // Sets actual_ to what the device delivers.
  virtual Status DoConfigure(const CameraSettings& settings) = 0;
  virtual Status DoStart() = 0;
  // Returns kLost when the device went away (the camera is then lost); never kStopped.
  virtual GrabStatus DoGrab(int timeout_ms, Frame* frame) = 0;
  virtual Status DoStop() = 0;
  // Releases everything, from any state but closed (a streaming device is stopped first).
  virtual void DoClose() = 0;
  // From lost, with the settings Reopen restores: the device opened and configured again.
  // Default: this backend cannot be reopened.
  virtual Status DoReopen(const CameraSettings& settings);
  // Default: no software trigger.
  virtual Status DoTrigger();

  // The device is gone: the camera is lost whatever the call it happens in returns.
  void MarkLost() { lost_mark_.store(true, std::memory_order_release); }
  // MarkLost was called during the current call.
  bool lost_marked() const { return lost_mark_.load(std::memory_order_acquire); }

  std::string name_;
  CameraSettings actual_;
  int index_ = 0;
  std::string end_error_;  // set by a finite backend before it returns kEnd early

 private:
  // Checks that the camera is in one of the given states; the error names the call and the state.
  Status Require(const char* call, std::initializer_list<CameraState> states) const;
  // Applies the table's outcome of a call: `success` or `failure`, unless the backend marked the
  // camera lost meanwhile.
  Status Finish(Status s, CameraState success, CameraState failure);
  void SetState(CameraState s) { state_.store(s, std::memory_order_release); }

  std::atomic<CameraState> state_{CameraState::kClosed};
  std::atomic<bool> lost_mark_{false};
  bool configured_once_ = false;  // Reopen has settings to restore
  CameraSettings last_settings_;
};

// Converts a frame of any supported format to Mono8 (dst: width×height, stride = width). Returns
// false for a buffer too short for its format and size, or an MJPEG that does not decode.
bool ConvertToMono8(PixelFormat format, const uint8_t* src, size_t src_bytes, int width, int height,
                    int src_stride, int mono16_shift, uint8_t* dst);

}  // namespace yubi
