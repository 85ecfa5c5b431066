// Statistics against published values: Wilson intervals from Newcombe (1998a, Table II),
// Newcombe's paired interval (1998b, example a), McNemar on textbook tables.
#include "pipeline/results/statistics.h"

#include <gtest/gtest.h>

#include <cmath>

#include "pipeline/core/check.h"

namespace pb {
namespace {

TEST(Wilson, MatchesNewcombesTable) {
  // Newcombe, Statistics in Medicine 17 (1998) 857-872, Table II, the score method.
  struct Case {
    int s, n;
    double low, high;
  } cases[] = {{81, 263, 0.2553, 0.3662}, {15, 148, 0.0624, 0.1605}, {0, 20, 0.0, 0.1611},
               {1, 29, 0.0061, 0.1718}};
  for (const auto& c : cases) {
    const Interval w = WilsonInterval(c.s, c.n);
    EXPECT_NEAR(w.low, c.low, 5e-5) << c.s << "/" << c.n;
    EXPECT_NEAR(w.high, c.high, 5e-5) << c.s << "/" << c.n;
  }
}

TEST(Wilson, EndsAndSymmetry) {
  const Interval all = WilsonInterval(20, 20);
  EXPECT_EQ(all.high, 1.0);
  EXPECT_NEAR(all.low, 1 - 0.1611, 5e-5);
  const Interval none = WilsonInterval(0, 0);
  EXPECT_EQ(none.low, 0.0);
  EXPECT_EQ(none.high, 1.0);
  // 8/10 and 2/10 mirror each other.
  const Interval a = WilsonInterval(8, 10), b = WilsonInterval(2, 10);
  EXPECT_NEAR(a.low, 1 - b.high, 1e-12);
  EXPECT_NEAR(a.low, 0.490162, 1e-6);
  EXPECT_NEAR(a.high, 0.943318, 1e-6);
  EXPECT_THROW(WilsonInterval(3, 2), CheckError);
  EXPECT_THROW(WilsonInterval(-1, 2), CheckError);
}

TEST(Binomial, ExactTwoSided) {
  EXPECT_DOUBLE_EQ(BinomialTwoSidedP(1, 10), 2.0 * 11 / 1024);  // 0.021484375
  EXPECT_DOUBLE_EQ(BinomialTwoSidedP(9, 10), 2.0 * 11 / 1024);
  EXPECT_DOUBLE_EQ(BinomialTwoSidedP(3, 15), 2.0 * (1 + 15 + 105 + 455) / 32768);
  EXPECT_DOUBLE_EQ(BinomialTwoSidedP(5, 10), 1.0);
  EXPECT_DOUBLE_EQ(BinomialTwoSidedP(0, 0), 1.0);
  EXPECT_DOUBLE_EQ(BinomialTwoSidedP(0, 1), 1.0);
  // Both branches (recurrence up to n = 1000, log space above) agree.
  // (values from exact integer arithmetic in Python)
  EXPECT_NEAR(BinomialTwoSidedP(480, 1000), 0.21744829320414094, 1e-12);
  EXPECT_NEAR(BinomialTwoSidedP(481, 1001), 0.22970881468650606, 1e-9);
  EXPECT_NEAR(BinomialTwoSidedP(400, 1000), 2.7284641560660184e-10, 1e-20);
  EXPECT_NEAR(BinomialTwoSidedP(2000, 4000), 1.0, 1e-12);
}

TEST(ChiSquare, SurvivalOfKnownQuantiles) {
  EXPECT_NEAR(ChiSquare1Survival(3.841458820694124), 0.05, 1e-12);
  EXPECT_NEAR(ChiSquare1Survival(6.634896601021214), 0.01, 1e-12);
  EXPECT_DOUBLE_EQ(ChiSquare1Survival(0), 1.0);
}

TEST(McNemar, ChiSquareWithContinuityCorrection) {
  // Agresti's presidential approval table: 794, 150, 86, 570.
  const McNemarResult r = McNemar(794, 150, 86, 570);
  EXPECT_EQ(r.method, "chi_square_cc");
  EXPECT_EQ(r.pairs, 1600);
  EXPECT_NEAR(r.statistic, 63.0 * 63.0 / 236, 1e-12);  // 16.82
  EXPECT_NEAR(r.p_value, 4.1146e-5, 1e-8);
  EXPECT_NEAR(r.difference, 64.0 / 1600, 1e-15);
  EXPECT_NEAR(r.rate_a, 944.0 / 1600, 1e-15);
  EXPECT_NEAR(r.rate_b, 880.0 / 1600, 1e-15);
  EXPECT_LT(r.difference_ci.low, r.difference);
  EXPECT_GT(r.difference_ci.high, r.difference);
  EXPECT_GT(r.difference_ci.low, 0);  // significant at 5 %, and so is the interval
}

TEST(McNemar, ExactForFewDiscordantPairs) {
  const McNemarResult r = McNemar(30, 1, 9, 10);
  EXPECT_EQ(r.method, "exact_binomial");
  EXPECT_DOUBLE_EQ(r.p_value, 0.021484375);
  EXPECT_EQ(r.statistic, 1);
  EXPECT_NEAR(r.difference, -8.0 / 50, 1e-15);
  // 24 discordant pairs are still exact, 25 switch to chi-square.
  EXPECT_EQ(McNemar(0, 12, 12, 0).method, "exact_binomial");
  EXPECT_DOUBLE_EQ(McNemar(0, 12, 12, 0).p_value, 1.0);
  EXPECT_EQ(McNemar(0, 13, 12, 0).method, "chi_square_cc");
  // No discordant pairs: nothing to test.
  const McNemarResult same = McNemar(5, 0, 0, 5);
  EXPECT_DOUBLE_EQ(same.p_value, 1.0);
  EXPECT_EQ(same.difference, 0);
}

TEST(PairedDifference, NewcombesExample) {
  // Newcombe, Statistics in Medicine 17 (1998) 2635-2650, example (a): 36, 12, 2, 0 gives
  // 0.0569 to 0.3404 with method 10.
  const Interval ci = PairedDifferenceInterval(36, 12, 2, 0);
  EXPECT_NEAR(ci.low, 0.0569, 5e-5);
  EXPECT_NEAR(ci.high, 0.3404, 5e-5);
  const McNemarResult r = McNemar(36, 12, 2, 0);
  EXPECT_NEAR(r.difference, 0.2, 1e-15);
  EXPECT_EQ(r.difference_ci.low, ci.low);
}

TEST(PairedDifference, DegenerateTables) {
  // All pairs fail for both: difference 0, interval symmetric and inside [-1, 1].
  const Interval z = PairedDifferenceInterval(0, 0, 0, 10);
  EXPECT_NEAR(z.low, -z.high, 1e-12);
  EXPECT_NEAR(z.high, 0.277533, 1e-6);
  const Interval none = PairedDifferenceInterval(0, 0, 0, 0);
  EXPECT_EQ(none.low, -1);
  EXPECT_EQ(none.high, 1);
  const Interval extreme = PairedDifferenceInterval(0, 20, 0, 0);
  EXPECT_LE(extreme.high, 1.0);
  EXPECT_GT(extreme.low, 0.5);
  // Swapping the planners mirrors the interval.
  const Interval ab = PairedDifferenceInterval(30, 10, 5, 5), ba = PairedDifferenceInterval(30, 5, 10, 5);
  EXPECT_NEAR(ab.low, -ba.high, 1e-12);
  EXPECT_NEAR(ab.high, -ba.low, 1e-12);
  EXPECT_NEAR(ab.low, -0.050565, 1e-6);
  EXPECT_NEAR(ab.high, 0.246013, 1e-6);
}

}  // namespace
}  // namespace pb
