// DSOR (Kurup and Bos 2021): hand-built clouds with known answers.
#include <arcfilter/filters/dsor.h>
#include <arcfilter/point_types.h>

#include <cmath>
#include <limits>

#include <pcl/point_types.h>

#include "test_utils.h"

namespace
{
  pcl::PointCloud<pcl::PointXYZ>::Ptr
  line (double x0, double step, int n, double y = 0.0)
  {
    pcl::PointCloud<pcl::PointXYZ>::Ptr c (new pcl::PointCloud<pcl::PointXYZ>);
    for (int i = 0; i < n; ++i)
      c->push_back (pcl::PointXYZ (float (x0 + i * step), float (y), 0.f));
    return c;
  }
}

TEST (DSOR, PublishedDefaults)
{
  arcfilter::DSOR<pcl::PointXYZ> f;
  EXPECT_EQ (f.getMeanK (), 5);
  EXPECT_DOUBLE_EQ (f.getStddevMulThresh (), 0.01);
  EXPECT_DOUBLE_EQ (f.getRangeMultiplier (), 0.05);
}

TEST (DSOR, GlobalThresholdIsMeanPlusSSigma)
{
  // Three points 1 m apart on a line, k = 2 (one other point): d = {1, 1, 1} -> mu 1, sigma 0.
  auto c = line (10.0, 1.0, 3);
  arcfilter::DSOR<pcl::PointXYZ> f;
  f.setMeanK (2);
  f.setInputCloud (c);
  pcl::Indices kept;
  f.filter (kept);
  EXPECT_NEAR (f.getGlobalThreshold (), 1.0, 1e-9);
  // T_d = 1 * 0.05 * r: 0.5 at 10 m, 0.55 at 11 m, 0.6 at 12 m, all below d = 1 -> none kept.
  EXPECT_TRUE (kept.empty ());
  // Beyond 20 m T_d > 1: all kept.
  c = line (21.0, 1.0, 3);
  f.setInputCloud (c);
  f.filter (kept);
  EXPECT_EQ (kept, (pcl::Indices{0, 1, 2}));
  // Exactly at the threshold (d == T_d at 20 m) is not kept (strict <).
  c = line (20.0, 1.0, 2);
  f.setInputCloud (c);
  f.filter (kept);
  EXPECT_EQ (kept, (pcl::Indices{1}));
}

TEST (DSOR, SparseFarPointKeptNearOutlierRemoved)
{
  // Two 0.1 m-spaced rows at 30 m and 60 m, plus one stray point 0.3 m off each row.
  // k = 5: interior d = 0.15 m, strays ~0.32 m, so T = mu + 0.01 sigma ~ 0.16 m.
  // At 30 m T_d ~ 0.24: interior kept, stray removed; at 60 m T_d ~ 0.48: the stray is kept.
  pcl::PointCloud<pcl::PointXYZ>::Ptr c (new pcl::PointCloud<pcl::PointXYZ>);
  for (int i = 0; i < 40; ++i)
    c->push_back (pcl::PointXYZ (30.f, -2.f + 0.1f * i, 0.f));
  for (int i = 0; i < 40; ++i)
    c->push_back (pcl::PointXYZ (60.f, -2.f + 0.1f * i, 0.f));
  c->push_back (pcl::PointXYZ (30.f, 0.f, 0.3f));  // 80: near stray
  c->push_back (pcl::PointXYZ (60.f, 0.f, 0.3f));  // 81: far stray
  arcfilter::DSOR<pcl::PointXYZ> f (true);
  f.setInputCloud (c);
  pcl::Indices kept;
  f.filter (kept);
  const auto has = [&] (int i) { return std::find (kept.begin (), kept.end (), i) != kept.end (); };
  EXPECT_FALSE (has (80));
  EXPECT_TRUE (has (81));
  for (int i = 2; i < 38; ++i)
    EXPECT_TRUE (has (i)) << i;
  for (int i = 40; i < 80; ++i)
    EXPECT_TRUE (has (i)) << i;
  EXPECT_GT (f.getGlobalThreshold (), 0.15);
  EXPECT_LT (f.getGlobalThreshold (), 0.2);
}

TEST (DSOR, RangeFromSensorOrigin)
{
  // The 21 m line of the threshold test, moved with the sensor: same decisions.
  auto c = line (121.0, 1.0, 3, 50.0);
  c->sensor_origin_ = Eigen::Vector4f (100.f, 50.f, 0.f, 0.f);
  arcfilter::DSOR<pcl::PointXYZ> f;
  f.setMeanK (2);
  f.setInputCloud (c);
  pcl::Indices kept;
  f.filter (kept);
  EXPECT_EQ (kept, (pcl::Indices{0, 1, 2}));
  c->sensor_origin_ = Eigen::Vector4f (115.f, 50.f, 0.f, 0.f);  // now 6-8 m away: removed
  f.filter (kept);
  EXPECT_TRUE (kept.empty ());
}

TEST (DSOR, TooFewNeighboursNegativeAndNaN)
{
  auto c = line (30.0, 0.5, 3);
  c->push_back (pcl::PointXYZ (std::numeric_limits<float>::quiet_NaN (), 0.f, 0.f));
  arcfilter::DSOR<pcl::PointXYZ> f (true);
  f.setInputCloud (c);  // k = 5 but only 3 finite points: nobody has 4 neighbours
  pcl::Indices kept;
  f.filter (kept);
  EXPECT_TRUE (kept.empty ());
  EXPECT_EQ (f.getRemovedIndices ()->size (), 4u);
  f.setMeanK (2);
  f.setNegative (true);
  f.filter (kept);
  EXPECT_TRUE (kept.empty ());  // d = 0.5 < T_d = 0.5 * 0.05 * 30: all inliers; NaN never kept
  f.setNegative (false);
  f.filter (kept);
  EXPECT_EQ (kept, (pcl::Indices{0, 1, 2}));
}
