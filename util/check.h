#pragma once

#include <initializer_list>
#include <string>
#include <string_view>

// How options structs are validated (docs/architecture.md, "Options"): every options struct whose
// fields have limits has `std::string Check() const`, which names the first bad field and its
// limits ("epipolar_px must be in [0.01, 100] (is -1)"), or returns "" when all are good. Whoever
// takes the options (a constructor, a config reader) calls it: a constructor throws InputError
// naming the options ("reconstruction: …"), a config reader fails at the section's place in the
// file. These helpers make the messages read the same everywhere.
namespace yubi::check {

// "" when lo <= value <= hi; else "<name> must be in [lo, hi] (is value)". NaN is out of range.
std::string Range(std::string_view name, double value, double lo, double hi);
// "" when value > 0; else "<name> must be positive (is value)". NaN is not positive.
std::string Positive(std::string_view name, double value);
// "" when value >= 0; else "<name> must not be negative (is value)".
std::string NonNegative(std::string_view name, double value);
// "" when value <= limit; else "<name> must not exceed <limit_name> (value > limit)".
std::string NotAbove(std::string_view name, double value, std::string_view limit_name,
                     double limit);
// "" when value >= lo; else "<name> must be at least lo (is value)".
std::string AtLeast(std::string_view name, double value, double lo);
// "" when `ok`; else the message.
inline std::string That(bool ok, std::string_view message) {
  return ok ? std::string() : std::string(message);
}
// The first problem of several ("" when none).
std::string First(std::initializer_list<std::string> problems);

}  // namespace yubi::check
