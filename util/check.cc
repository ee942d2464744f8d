#include "util/check.h"

#include <iomanip>
#include <sstream>

namespace yubi::check {
namespace {

std::string Number(double v) {
  std::ostringstream s;
  s << std::setprecision(12) << v;
  return s.str();
}

}  // namespace

std::string Range(std::string_view name, double value, double lo, double hi) {
  if (value >= lo && value <= hi) return "";
  return std::string(name) + " must be in [" + Number(lo) + ", " + Number(hi) + "] (is " +
         Number(value) + ")";
}

std::string Positive(std::string_view name, double value) {
  if (value > 0) return "";
  return std::string(name) + " must be positive (is " + Number(value) + ")";
}

std::string NonNegative(std::string_view name, double value) {
  if (value >= 0) return "";
  return std::string(name) + " must not be negative (is " + Number(value) + ")";
}

std::string NotAbove(std::string_view name, double value, std::string_view limit_name,
                     double limit) {
  if (value <= limit) return "";
  return std::string(name) + " must not exceed " + std::string(limit_name) + " (" + Number(value) +
         " > " + Number(limit) + ")";
}

std::string AtLeast(std::string_view name, double value, double lo) {
  if (value >= lo) return "";
  return std::string(name) + " must be at least " + Number(lo) + " (is " + Number(value) + ")";
}

std::string First(std::initializer_list<std::string> problems) {
  for (const std::string& p : problems)
    if (!p.empty()) return p;
  return "";
}

}  // namespace yubi::check
