#pragma once

// For tests and benchmarks that open GigE Vision cameras (Aravis) or bind network sockets: they run
// only inside a private network namespace (`unshare -n sh -c 'ip link set lo up; …'`), where
// loopback is the only interface, so that nothing they do reaches a real network.

#include <net/if.h>

#include <cerrno>
#include <cstring>
#include <string>

namespace yubi::testing {

// True when loopback is the only network interface this process can see; else false, with the
// reason in *why (when given). if_nameindex() asks the kernel about the caller's own namespace
// (unlike /sys/class/net, which shows the namespace sysfs was mounted in and still lists the
// host's interfaces inside `unshare -n`).
inline bool OnlyLoopback(std::string* why = nullptr) {
  struct if_nameindex* list = if_nameindex();
  if (list == nullptr) {
    if (why) *why = std::string("if_nameindex failed: ") + std::strerror(errno);
    return false;
  }
  std::string others;
  for (struct if_nameindex* i = list; i->if_name != nullptr; ++i)
    if (std::strcmp(i->if_name, "lo") != 0)
      others += (others.empty() ? "" : ", ") + std::string(i->if_name);
  if_freenameindex(list);
  if (!others.empty() && why) *why = "network interfaces other than lo are visible: " + others;
  return others.empty();
}

}  // namespace yubi::testing
