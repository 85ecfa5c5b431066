// Algorithm 1 (incremental clustering) of the main paper on point sets with known answers.
#include <gtest/gtest.h>

#include "pipeline/core/check.h"
#include "pipeline/perception/gmm.h"

namespace pb {
namespace {

cv::Mat Points(const std::vector<std::vector<double>>& rows) {
  cv::Mat m(static_cast<int>(rows.size()), static_cast<int>(rows[0].size()), CV_64F);
  for (int i = 0; i < m.rows; ++i)
    for (int j = 0; j < m.cols; ++j) m.at<double>(i, j) = rows[i][j];
  return m;
}

TEST(IncrementalClustering, KnownPointSetGivesExactClustersAndCentres) {
  // theta = 1: 0 opens c1; 0.5 joins (c1 = 0.25); 5 opens c2; 0.2 joins c1 (c1 = 0.7 / 3);
  // 5.4 joins c2 (c2 = 5.2); 10 opens c3.
  const cv::Mat p = Points({{0, 0, 0}, {0.5, 0, 0}, {5, 0, 0}, {0.2, 0, 0}, {5.4, 0, 0},
                            {10, 1, 0}});
  const IncrementalClusters c = IncrementalClustering(p, 1.0);
  ASSERT_EQ(c.k, 3);
  ASSERT_EQ(c.centres.rows, 3);
  ASSERT_EQ(c.centres.cols, 3);
  EXPECT_NEAR(c.centres.at<double>(0, 0), 0.7 / 3.0, 1e-12);
  EXPECT_NEAR(c.centres.at<double>(1, 0), 5.2, 1e-12);
  EXPECT_NEAR(c.centres.at<double>(2, 0), 10.0, 1e-12);
  EXPECT_NEAR(c.centres.at<double>(2, 1), 1.0, 1e-12);
  EXPECT_EQ(c.sizes, (std::vector<int>{3, 2, 1}));
}

TEST(IncrementalClustering, DistanceEqualToThetaOpensANewCluster) {
  // The test of line 9 is strict: d_min < theta.
  const IncrementalClusters c = IncrementalClustering(Points({{0, 0}, {3, 4}}), 5.0);
  EXPECT_EQ(c.k, 2);
  const IncrementalClusters d = IncrementalClustering(Points({{0, 0}, {3, 4}}), 5.0001);
  EXPECT_EQ(d.k, 1);
  EXPECT_NEAR(d.centres.at<double>(0, 0), 1.5, 1e-12);
  EXPECT_NEAR(d.centres.at<double>(0, 1), 2.0, 1e-12);
}

TEST(IncrementalClustering, OrderMattersAsInThePseudocode) {
  // The running mean drifts: 0, 0.9 -> 0.45; 1.7 is 1.25 away -> a new cluster.
  EXPECT_EQ(IncrementalClustering(Points({{0}, {0.9}, {1.7}}), 1.0).k, 2);
  // Another order: 0.9; 1.7 (0.8 away) joins -> 1.3; 0 (1.3 away) opens a cluster.
  const IncrementalClusters c = IncrementalClustering(Points({{0.9}, {1.7}, {0}}), 1.0);
  EXPECT_EQ(c.k, 2);
  EXPECT_NEAR(c.centres.at<double>(0, 0), 1.3, 1e-12);
  EXPECT_EQ(c.sizes, (std::vector<int>{2, 1}));
}

TEST(IncrementalClustering, FloatInputAndEmptyInput) {
  cv::Mat f = (cv::Mat_<float>(4, 1) << 0.f, 0.1f, 0.3f, 0.35f);
  const IncrementalClusters c = IncrementalClustering(f, 0.15);
  // 0; 0.1 joins -> 0.05; 0.3 (0.25 away) opens; 0.35 joins it -> 0.325.
  ASSERT_EQ(c.k, 2);
  EXPECT_NEAR(c.centres.at<double>(0, 0), 0.05, 1e-6);
  EXPECT_NEAR(c.centres.at<double>(1, 0), 0.325, 1e-6);
  EXPECT_EQ(IncrementalClustering(cv::Mat(0, 3, CV_32F), 0.1).k, 0);
}

TEST(IncrementalClustering, BadInputThrows) {
  EXPECT_THROW(IncrementalClustering(Points({{0}}), 0.0), InputError);
  EXPECT_THROW(IncrementalClustering(cv::Mat(2, 2, CV_8U, cv::Scalar(1)), 1.0), InputError);
  cv::Mat nan = (cv::Mat_<double>(1, 1) << std::nan(""));
  EXPECT_THROW(IncrementalClustering(nan, 1.0), InputError);
}

}  // namespace
}  // namespace pb
