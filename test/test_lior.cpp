// pcl::RadiusOutlierRemoval<arcfilter::PointXYZIL> is compiled here, as PCL requires for custom types;
// it also exercises arcfilter's header-only path (impl/*.hpp pulled in by PCL_NO_PRECOMPILE).
#define PCL_NO_PRECOMPILE
#include <arcfilter/filters/lior.h>
#include <arcfilter/point_types.h>

#include <limits>

#include <pcl/filters/radius_outlier_removal.h>

#include "test_utils.h"

namespace
{
  template <typename PointT> pcl::Indices
  runLior (const typename pcl::PointCloud<PointT>::ConstPtr &cloud, float thr, double r, int k, bool negative = false)
  {
    arcfilter::LIOR<PointT> f;
    f.setInputCloud (cloud);
    f.setIntensityThreshold (thr);
    f.setRadiusSearch (r);
    f.setMinNeighborsInRadius (k);
    f.setNegative (negative);
    pcl::Indices out;
    f.filter (out);
    return out;
  }

  /** Independent truth: high-intensity points, plus low ones that pcl::RadiusOutlierRemoval keeps. */
  template <typename PointT> pcl::Indices
  reference (const typename pcl::PointCloud<PointT>::ConstPtr &cloud, float thr, double r, int k)
  {
    pcl::RadiusOutlierRemoval<PointT> ror;
    ror.setInputCloud (cloud);
    ror.setRadiusSearch (r);
    ror.setMinNeighborsInRadius (k);
    pcl::Indices ror_kept;
    ror.filter (ror_kept);
    std::vector<bool> saved (cloud->size (), false);
    for (auto i : ror_kept)
      saved[i] = true;
    pcl::Indices out;
    for (std::size_t i = 0; i < cloud->size (); ++i)
      if ((*cloud)[i].intensity >= thr || saved[i])
        out.push_back (static_cast<pcl::index_t> (i));
    return out;
  }
}

TEST (LIOR, HandBuiltCase)
{
  pcl::PointCloud<pcl::PointXYZI>::Ptr cloud (new pcl::PointCloud<pcl::PointXYZI>);
  auto add = [&] (float x, float y, float i) {
    pcl::PointXYZI p;
    p.x = x; p.y = y; p.z = 0.f; p.intensity = i;
    cloud->push_back (p);
  };
  add (0.f, 0.f, 50.f);   // 0: bright and isolated: kept
  add (10.f, 0.f, 2.f);   // 1: dark and isolated: removed
  add (20.f, 0.f, 2.f);   // 2: dark, two neighbours: saved
  add (20.5f, 0.f, 40.f); // 3: bright: kept
  add (20.f, 0.5f, 3.f);  // 4: dark, neighbours 2 and 3: saved
  add (30.f, 0.f, 10.f);  // 5: exactly at the threshold: kept
  add (40.f, 0.f, std::numeric_limits<float>::quiet_NaN ()); // 6: unknown intensity, isolated: removed
  EXPECT_EQ ((runLior<pcl::PointXYZI> (cloud, 10.f, 1.0, 2)), (pcl::Indices{0, 2, 3, 4, 5}));
  EXPECT_EQ ((runLior<pcl::PointXYZI> (cloud, 10.f, 1.0, 2, true)), (pcl::Indices{1, 6}));
  EXPECT_EQ ((runLior<pcl::PointXYZI> (cloud, 10.f, 1.0, 3)), (pcl::Indices{0, 3, 5}));
}

TEST (LIOR, MatchesIntensityThenPclRadiusRule)
{
  for (std::uint32_t seed : {3u, 4u})
  {
    const auto cloud = arcfilter_test::randomCloud<pcl::PointXYZI> (3000, 20.f, seed);
    for (float thr : {5.f, 10.f, 30.f})
      for (double r : {0.8, 1.5})
        EXPECT_EQ ((runLior<pcl::PointXYZI> (cloud, thr, r, 2)), (reference<pcl::PointXYZI> (cloud, thr, r, 2)));
  }
}

TEST (LIOR, MatchesReferenceOnWads)
{
  const auto wads = arcfilter_test::sharedFrames ("wads36");
  if (wads.empty ())
    GTEST_SKIP () << "../shared/data not present";
  const auto cloud = arcfilter_test::loadOrDie<arcfilter::PointXYZIL> (wads.front ());
  const auto got = runLior<arcfilter::PointXYZIL> (cloud, 10.f, 0.5, 2);
  EXPECT_EQ (got, (reference<arcfilter::PointXYZIL> (cloud, 10.f, 0.5, 2)));
  EXPECT_LT (got.size (), cloud->size ());
}

TEST (LIOR, RangeDependentThreshold)
{
  arcfilter::LIOR<pcl::PointXYZI> f;
  f.setIntensityThreshold (40.f);
  EXPECT_FLOAT_EQ (f.thresholdAt (1.0), 40.f);
  EXPECT_FLOAT_EQ (f.thresholdAt (100.0), 40.f);
  f.setRangeDependentThreshold (true, 2.0, 50.0);
  EXPECT_FLOAT_EQ (f.thresholdAt (2.0), 40.f);
  EXPECT_FLOAT_EQ (f.thresholdAt (4.0), 10.f);  // (2/4)^2 * 40
  EXPECT_FLOAT_EQ (f.thresholdAt (20.0), 0.4f);
  EXPECT_LT (f.thresholdAt (60.0), -1e30f);     // beyond the detection range: never a candidate

  // Same intensity 5, isolated: removed at 2 m (threshold 40), kept at 20 m (0.4) and 60 m.
  pcl::PointCloud<pcl::PointXYZI>::Ptr cloud (new pcl::PointCloud<pcl::PointXYZI>);
  for (float x : {2.f, 20.f, 60.f})
  {
    pcl::PointXYZI p;
    p.x = x; p.y = 0.f; p.z = 0.f; p.intensity = 5.f;
    cloud->push_back (p);
  }
  cloud->sensor_origin_ = Eigen::Vector4f (0.f, 0.f, 0.f, 0.f);
  f.setInputCloud (cloud);
  pcl::Indices kept;
  f.filter (kept);
  EXPECT_EQ (kept, (pcl::Indices{1, 2}));

  // Range is measured from the cloud's sensor origin.
  cloud->sensor_origin_ = Eigen::Vector4f (18.f, 0.f, 0.f, 0.f);
  f.filter (kept);
  EXPECT_EQ (kept, (pcl::Indices{0, 2}));
}

TEST (LIOR, NonFiniteAndEmpty)
{
  pcl::PointCloud<pcl::PointXYZI>::Ptr cloud (new pcl::PointCloud<pcl::PointXYZI>);
  arcfilter::LIOR<pcl::PointXYZI> f (true);
  f.setInputCloud (cloud);
  pcl::Indices kept;
  f.filter (kept);
  EXPECT_TRUE (kept.empty ());

  pcl::PointXYZI p;
  p.x = std::numeric_limits<float>::quiet_NaN (); p.y = 0.f; p.z = 0.f; p.intensity = 100.f;
  cloud->push_back (p);
  cloud->is_dense = false;
  for (bool negative : {false, true})
  {
    f.setNegative (negative);
    f.filter (kept);
    EXPECT_TRUE (kept.empty ());
    EXPECT_EQ (*f.getRemovedIndices (), (pcl::Indices{0}));
  }
}
