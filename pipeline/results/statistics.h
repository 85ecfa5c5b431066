// Statistics for pick campaigns: confidence intervals for success rates and the paired
// comparison of two planners on the same seeded scenes. Pure functions, no I/O.
//
// Success rates use the Wilson score interval (good coverage for small n and rates near 0 or 1,
// unlike the normal "Wald" interval). Two planners run on the same (scenario, trial) seeds give
// paired outcomes; they are compared with McNemar's test on the discordant pairs and the
// difference of success rates with Newcombe's paired score interval (method 10 in Newcombe,
// Statistics in Medicine 17, 1998, 2635-2650), which is built from the two Wilson intervals.
#pragma once

#include <string>

namespace pb {

struct Interval {
  double low = 0, high = 0;
};

// The standard normal quantile for a two-sided 95 % interval.
inline constexpr double kZ95 = 1.959963984540054;

// Wilson score interval for `successes` out of `trials`. trials == 0 gives {0, 1} (nothing is
// known). Throws CheckError for negative counts or successes > trials.
Interval WilsonInterval(int successes, int trials, double z = kZ95);

// Exact two-sided binomial test of k successes in n trials against p = 1/2: the probability of
// an outcome at least as far from n/2 as k, i.e. min(1, 2 * P(X <= min(k, n - k))).
double BinomialTwoSidedP(int k, int n);

// P(X > x) for a chi-square variable with one degree of freedom (= erfc(sqrt(x / 2))).
double ChiSquare1Survival(double x);

// Discordant pairs below this count use the exact binomial test, at or above it the
// chi-square approximation with continuity correction (the usual rule of thumb: the
// approximation is poor for b + c < 25).
inline constexpr int kMcNemarExactBelow = 25;

// McNemar's test and the paired difference for planners A and B on the same scenes.
struct McNemarResult {
  int both_success = 0, only_a = 0, only_b = 0, both_fail = 0;
  int pairs = 0;
  double rate_a = 0, rate_b = 0;
  double difference = 0;      // rate_a - rate_b = (only_a - only_b) / pairs
  Interval difference_ci;     // 95 %, Newcombe's paired score interval; {-1, 1} for no pairs
  std::string method;         // "exact_binomial" or "chi_square_cc"
  double statistic = 0;       // chi_square_cc: (|b - c| - 1)^2 / (b + c); exact: min(b, c)
  double p_value = 1;         // two-sided
};

McNemarResult McNemar(int both_success, int only_a, int only_b, int both_fail, double z = kZ95);

// Newcombe's paired interval for p_a - p_b from the 2x2 table of pairs (exposed for tests).
Interval PairedDifferenceInterval(int both_success, int only_a, int only_b, int both_fail,
                                  double z = kZ95);

}  // namespace pb
