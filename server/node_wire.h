#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "capture/observation.h"

namespace yubi {

// The camera node's messages (docs/nodes.md, docs/protocol.md): what `yubi node` publishes and a
// session's node source reads, in MessagePack. Every message is an array whose first element is
// the schema version; a reader refuses any other version whole.
constexpr int kNodeSchemaVersion = 1;  // yubi.node/1

// One camera's result for one frame.
struct NodeCameraFrame {
  std::string name;                  // the rig's camera name
  uint64_t frame_id = 0;             // as the camera delivered it
  int64_t device_timestamp_ns = -1;  // the camera's own clock (IEEE 1588 on GigE), -1: none
  int64_t grab_clock_ns = 0;         // the node's CLOCK_REALTIME at grab (PTP-disciplined)
  std::vector<Observation> blobs;
};

// One of the node's frame sets: every camera of the node that delivered this frame.
struct NodeFrame {
  std::string node;
  uint64_t seq = 0;             // frame messages sent before this one (gaps: messages lost)
  int64_t sent_clock_ns = 0;    // the node's CLOCK_REALTIME when sent
  int64_t node_latency_ns = 0;  // on the node: last camera's grab to send
  int64_t frame = 0;            // the node's frame-set number
  std::vector<NodeCameraFrame> cameras;
};

// A node camera's counters (the node's acquisition thread, as `status` shows them).
struct NodeCameraStatus {
  std::string name;
  std::string state;  // closed, open, configured, streaming, stopped, lost
  uint64_t frames = 0, dropped = 0, incomplete = 0, timeouts = 0, lost = 0;
  double fps = 0;
  std::string error;
};

// About once a second: the node's cameras' counters.
struct NodeStatus {
  std::string node;
  uint64_t frames_sent = 0;   // frame messages sent so far
  int64_t sent_clock_ns = 0;  // the node's CLOCK_REALTIME when sent
  std::vector<NodeCameraStatus> cameras;
};

struct NodeMessage {
  enum class Kind { kFrame, kStatus } kind = Kind::kFrame;
  NodeFrame frame;    // kind kFrame
  NodeStatus status;  // kind kStatus
};

std::string EncodeNodeFrame(const NodeFrame& frame);
std::string EncodeNodeStatus(const NodeStatus& status);

// Reads one message of any bytes. On failure returns false with `error` saying what is wrong and
// where ("schema version 2 (this side speaks 1)", "cameras[3].blobs[0]: expected 6 numbers", ...).
bool DecodeNodeMessage(const void* data, size_t size, NodeMessage* out, std::string* error);

}  // namespace yubi
