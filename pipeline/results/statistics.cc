#include "pipeline/results/statistics.h"

#include <algorithm>
#include <cmath>

#include "pipeline/core/check.h"

namespace pb {

// Written by hand: the formulas are short and closed-form, and none of the project's
// dependencies (Eigen, OpenCV, PCL) ships them.

Interval WilsonInterval(int successes, int trials, double z) {
  PB_CHECK(trials >= 0 && successes >= 0 && successes <= trials,
           "successes = " << successes << ", trials = " << trials);
  if (trials == 0) return {0.0, 1.0};
  const double n = trials;
  const double p = successes / n;
  const double z2 = z * z;
  const double centre = (p + z2 / (2 * n)) / (1 + z2 / n);
  const double half = z / (1 + z2 / n) * std::sqrt(p * (1 - p) / n + z2 / (4 * n * n));
  // Exact ends for 0 and n (the formula gives them up to rounding).
  const double low = successes == 0 ? 0.0 : std::max(0.0, centre - half);
  const double high = successes == trials ? 1.0 : std::min(1.0, centre + half);
  return {low, high};
}

double BinomialTwoSidedP(int k, int n) {
  PB_CHECK(n >= 0 && k >= 0 && k <= n, "k = " << k << ", n = " << n);
  if (n == 0) return 1.0;
  const int m = std::min(k, n - k);
  double tail = 0;
  if (n <= 1000) {
    // P(X = i) by the recurrence P(i + 1) = P(i) (n - i) / (i + 1) from 2^-n (a normal double
    // for n <= 1000): exact to rounding for the small counts the exact test is used for.
    double pmf = std::ldexp(1.0, -n);
    for (int i = 0; i <= m; ++i) {
      tail += pmf;
      pmf = pmf * (n - i) / (i + 1);
    }
  } else {
    // Log space, so that large n does not underflow.
    const double log_half_n = n * std::log(0.5);
    for (int i = 0; i <= m; ++i) {
      const double log_choose = std::lgamma(n + 1.0) - std::lgamma(i + 1.0) - std::lgamma(n - i + 1.0);
      tail += std::exp(log_choose + log_half_n);
    }
  }
  return std::min(1.0, 2 * tail);
}

double ChiSquare1Survival(double x) {
  PB_CHECK(x >= 0 && std::isfinite(x), "x = " << x);
  return std::erfc(std::sqrt(x / 2));
}

Interval PairedDifferenceInterval(int a, int b, int c, int d, double z) {
  PB_CHECK(a >= 0 && b >= 0 && c >= 0 && d >= 0,
           "table " << a << ", " << b << ", " << c << ", " << d);
  const int n = a + b + c + d;
  if (n == 0) return {-1.0, 1.0};
  const double p1 = double(a + b) / n, p2 = double(a + c) / n;
  const Interval w1 = WilsonInterval(a + b, n, z), w2 = WilsonInterval(a + c, n, z);
  // Correlation of the paired outcomes; 0 where a margin is empty (then the table carries no
  // information about it).
  const double denom = double(a + b) * (c + d) * (a + c) * (b + d);
  const double phi = denom > 0 ? (double(a) * d - double(b) * c) / std::sqrt(denom) : 0.0;
  const double d1 = p1 - w1.low, e1 = w1.high - p1;
  const double d2 = p2 - w2.low, e2 = w2.high - p2;
  const double diff = p1 - p2;
  const double lower = std::sqrt(std::max(0.0, d1 * d1 - 2 * phi * d1 * e2 + e2 * e2));
  const double upper = std::sqrt(std::max(0.0, e1 * e1 - 2 * phi * e1 * d2 + d2 * d2));
  return {std::max(-1.0, diff - lower), std::min(1.0, diff + upper)};
}

McNemarResult McNemar(int both_success, int only_a, int only_b, int both_fail, double z) {
  McNemarResult r;
  r.both_success = both_success;
  r.only_a = only_a;
  r.only_b = only_b;
  r.both_fail = both_fail;
  r.pairs = both_success + only_a + only_b + both_fail;
  r.difference_ci = PairedDifferenceInterval(both_success, only_a, only_b, both_fail, z);
  if (r.pairs > 0) {
    r.rate_a = double(both_success + only_a) / r.pairs;
    r.rate_b = double(both_success + only_b) / r.pairs;
    r.difference = double(only_a - only_b) / r.pairs;
  }
  const int discordant = only_a + only_b;
  if (discordant < kMcNemarExactBelow) {
    r.method = "exact_binomial";
    r.statistic = std::min(only_a, only_b);
    r.p_value = BinomialTwoSidedP(only_a, discordant);
  } else {
    r.method = "chi_square_cc";
    const double excess = std::max(0.0, std::abs(only_a - only_b) - 1.0);
    r.statistic = excess * excess / discordant;
    r.p_value = ChiSquare1Survival(r.statistic);
  }
  return r;
}

}  // namespace pb
