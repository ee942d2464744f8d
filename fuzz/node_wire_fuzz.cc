// A camera node's message (server/node_wire.cc, DecodeNodeMessage, schema yubi.node/1): any bytes
// on a session's node socket. A refusal must say what is wrong; a message that is read must be
// written back (EncodeNodeFrame / EncodeNodeStatus) into bytes that read as the same message and
// that write back into the same bytes.

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "server/node_wire.h"

namespace {

bool Same(const yubi::Observation& a, const yubi::Observation& b) {
  // Bit for bit: the wire's float32s carry the values exactly.
  return std::memcmp(&a.x, &b.x, sizeof a.x) == 0 && std::memcmp(&a.y, &b.y, sizeof a.y) == 0 &&
         std::memcmp(&a.area, &b.area, sizeof a.area) == 0 &&
         std::memcmp(&a.peak, &b.peak, sizeof a.peak) == 0 &&
         std::memcmp(&a.roundness, &b.roundness, sizeof a.roundness) == 0 && a.flags == b.flags;
}

bool Same(const yubi::NodeFrame& a, const yubi::NodeFrame& b) {
  if (a.node != b.node || a.seq != b.seq || a.sent_clock_ns != b.sent_clock_ns ||
      a.node_latency_ns != b.node_latency_ns || a.frame != b.frame ||
      a.cameras.size() != b.cameras.size())
    return false;
  for (size_t i = 0; i < a.cameras.size(); ++i) {
    const yubi::NodeCameraFrame &c = a.cameras[i], &d = b.cameras[i];
    if (c.name != d.name || c.frame_id != d.frame_id ||
        c.device_timestamp_ns != d.device_timestamp_ns || c.grab_clock_ns != d.grab_clock_ns ||
        c.blobs.size() != d.blobs.size())
      return false;
    for (size_t k = 0; k < c.blobs.size(); ++k)
      if (!Same(c.blobs[k], d.blobs[k])) return false;
  }
  return true;
}

bool Same(const yubi::NodeStatus& a, const yubi::NodeStatus& b) {
  if (a.node != b.node || a.frames_sent != b.frames_sent || a.sent_clock_ns != b.sent_clock_ns ||
      a.cameras.size() != b.cameras.size())
    return false;
  for (size_t i = 0; i < a.cameras.size(); ++i) {
    const yubi::NodeCameraStatus &c = a.cameras[i], &d = b.cameras[i];
    if (c.name != d.name || c.state != d.state || c.frames != d.frames || c.dropped != d.dropped ||
        c.incomplete != d.incomplete || c.timeouts != d.timeouts || c.lost != d.lost ||
        std::memcmp(&c.fps, &d.fps, sizeof c.fps) != 0 || c.error != d.error)
      return false;
  }
  return true;
}

std::string Encode(const yubi::NodeMessage& m) {
  return m.kind == yubi::NodeMessage::Kind::kFrame ? yubi::EncodeNodeFrame(m.frame)
                                                   : yubi::EncodeNodeStatus(m.status);
}

[[noreturn]] void Fail(const char* what, const std::string& detail) {
  std::fprintf(stderr, "node_wire: %s%s%s\n", what, detail.empty() ? "" : ": ", detail.c_str());
  std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const bool verbose = std::getenv("YUBI_FUZZ_VERBOSE") != nullptr;
  yubi::NodeMessage m;
  std::string error;
  if (!yubi::DecodeNodeMessage(data, size, &m, &error)) {
    if (error.empty()) Fail("a message refused without saying why", "");
    // To see why a seed is refused: YUBI_FUZZ_VERBOSE=1 fuzz_node_wire -runs=0 corpus/node_wire
    if (verbose) std::fprintf(stderr, "refused: %s\n", error.c_str());
    return 0;
  }
  const std::string bytes = Encode(m);
  yubi::NodeMessage again;
  if (!yubi::DecodeNodeMessage(bytes.data(), bytes.size(), &again, &error))
    Fail("a message read, written back, is refused", error);
  if (again.kind != m.kind) Fail("a message written back reads as another kind", "");
  if (m.kind == yubi::NodeMessage::Kind::kFrame ? !Same(m.frame, again.frame)
                                                : !Same(m.status, again.status))
    Fail("a message written back reads as another message", "");
  if (Encode(again) != bytes) Fail("a message written back twice gives other bytes", "");
  return 0;
}
