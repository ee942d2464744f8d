#pragma once

#include <string>
#include <utility>
#include <vector>

namespace yubi {

// A calibration's overall judgement, shared by the intrinsic, wand and ground steps. Tools write a
// rig only for kGood and kMarginal; kBad comes with reasons that name the camera and the problem.
enum class Verdict { kGood = 0, kMarginal = 1, kBad = 2 };

inline const char* VerdictName(Verdict v) {
  switch (v) {
    case Verdict::kGood:
      return "good";
    case Verdict::kMarginal:
      return "marginal";
    case Verdict::kBad:
      return "bad";
  }
  return "?";
}

// Collects reasons and keeps the worst verdict seen.
struct VerdictBuilder {
  Verdict verdict = Verdict::kGood;
  std::vector<std::string> reasons;
  void Add(Verdict v, std::string reason) {
    if (v > verdict) verdict = v;
    if (v != Verdict::kGood) reasons.push_back(std::move(reason));
  }
};

}  // namespace yubi
