#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>

#include "calibration/rig.h"
#include "server/camera_images.h"
#include "server/sinks.h"
#include "server/stream_json.h"

namespace yubi {

// The newest of a stream of messages, for readers that each take the newest when they are ready
// (a latest-value slot): a writer never waits for a reader, a reader never sees a message twice and
// skips those it was too slow for. Messages are decimated to at most one per min_interval_ns.
class LatestSlot {
 public:
  explicit LatestSlot(int64_t min_interval_ns = 0) : min_interval_ns_(min_interval_ns) {}
  // Whether a message offered at now_ns would be kept: asked before building one.
  bool Due(int64_t now_ns) const;
  // Makes `message` the newest (a pointer swap under a lock no reader holds for longer).
  void Put(std::shared_ptr<const std::string> message, int64_t now_ns);
  // The newest message after number *seq (which it updates), waiting up to timeout_ns for one;
  // null on timeout or once closed.
  std::shared_ptr<const std::string> WaitNewer(uint64_t* seq, int64_t timeout_ns);
  uint64_t seq() const;
  // Wakes every reader; WaitNewer returns null from then on.
  void Close();

 private:
  const int64_t min_interval_ns_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::shared_ptr<const std::string> message_;
  uint64_t seq_ = 0;
  int64_t last_ns_ = 0;
  bool closed_ = false;
};

struct ViewerOptions {
  std::string http = "127.0.0.1:7780";  // HOST:PORT to bind
  std::string root;                     // the page's files (index.html, viewer.js, three.js, ...)
  std::string token;             // an access token the page must give (required beyond loopback)
  double max_hz = 60;            // frames a second to each browser, at most
  int max_clients = 64;          // browsers at once; more are refused
  bool replay = false;           // the session replays a recording (the page offers pause and step)
  std::function<bool()> paused;  // whether the replay is paused (told to each page on connecting)
  // The cameras' grey images a page may ask for (null: none; the page is told so).
  std::shared_ptr<CameraImageTap> camera_images;
};

// Whether HOST:PORT binds loopback only (127.x.x.x, localhost, [::1]).
bool IsLoopbackHttp(const std::string& http);
// A random access token (32 hex digits) from the system's random source.
std::string MakeAccessToken();

// The live viewer (docs/viewer.md): an HTTP server for the page's files and a WebSocket at /ws
// that streams the tracked frames, per camera blobs and reprojections, and the status. Consume
// only builds the newest frame's message (at most max_hz, and only while a browser watches) into a
// latest-value slot; each browser's own connection thread sends it when the page asks for the next
// frame, so a slow or stalled browser holds nothing but its own thread. Control requests from the
// page (status, recording, pause and step of a replay) go to `answer`.
class ViewerSink : public FrameSetSink {
 public:
  using Answer = std::function<std::string(const std::string& request)>;
  // Binds options.http; throws InputError naming the address when it cannot, or when it is not
  // loopback and there is no token.
  ViewerSink(const ViewerOptions& options, const Rig& rig, const std::string& marker_set_path,
             FrameJsonOptions json, Answer answer);
  ~ViewerSink() override;
  void Consume(const TrackedFrameSet& frame) override;
  void Status(const std::string& status_json) override;
  // The page's address (with the token, when there is one).
  std::string url() const;
  int clients() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace yubi
