#pragma once

#include <vector>

namespace yubi {

// Summary statistics of a sample; each of an empty sample (or of one value, for Std) is 0.
double Mean(const std::vector<double>& v);
// The sample standard deviation (n − 1 in the denominator).
double Std(const std::vector<double>& v);
// The middle value: of an even count, the upper of the two middle ones (no averaging), so that
// the median is always one of the values.
double Median(std::vector<double> v);

}  // namespace yubi
