// DROR (Charron et al. 2018): hand-built rings with known answers.
#include <arcfilter/filters/dror.h>
#include <arcfilter/point_types.h>

#include <cmath>
#include <limits>

#include <pcl/point_types.h>

#include "test_utils.h"

namespace
{
  const double kAlpha = 0.2 * M_PI / 180.0;  // VLP-16 azimuth step

  // n returns of one horizontal ring at range r (sensor frame), every other firing (2 alpha apart):
  // a neighbour 2 r alpha away is inside SR = 3 r alpha, the next one (4 r alpha) is not.
  void
  addRing (pcl::PointCloud<pcl::PointXYZ> &c, double r, int n, double a0 = 0.0)
  {
    for (int i = 0; i < n; ++i)
    {
      const double a = a0 + i * 2 * kAlpha;
      c.push_back (pcl::PointXYZ (float (r * std::cos (a)), float (r * std::sin (a)), 0.f));
    }
  }

  pcl::Indices
  run (const pcl::PointCloud<pcl::PointXYZ>::Ptr &c, bool negative = false, arcfilter::DROR<pcl::PointXYZ> *out = nullptr)
  {
    arcfilter::DROR<pcl::PointXYZ> f (true);
    f.setInputCloud (c);
    f.setNegative (negative);
    pcl::Indices kept;
    f.filter (kept);
    if (out)
      *out = f;
    return kept;
  }
}

TEST (DROR, PublishedDefaults)
{
  arcfilter::DROR<pcl::PointXYZ> f;
  EXPECT_DOUBLE_EQ (f.getRadiusMultiplier (), 3.0);
  EXPECT_NEAR (f.getAzimuthResolution (), kAlpha, 1e-12);
  EXPECT_DOUBLE_EQ (f.getMinSearchRadius (), 0.04);
  EXPECT_EQ (f.getMinNeighbors (), 3);
  // SR = max(3 * r * alpha, 0.04): 0.5236 m at 50 m, SR_min below 0.076 m.
  EXPECT_NEAR (f.searchRadius (50.0), 3 * 50 * kAlpha, 1e-12);
  EXPECT_DOUBLE_EQ (f.searchRadius (0.05), 0.04);
}

TEST (DROR, RingKeptAtEveryRangeIsolatedPointRemoved)
{
  // The same 5-return ring segment at 5, 50 and 100 m: consecutive returns are 2 r alpha apart,
  // within SR = 3 r alpha, so the inner points have 2 neighbours + self = 3 = k_min: kept.
  // End points have 1 + self = 2 < 3 -> removed. A lone point at each range is removed.
  for (double r : {5.0, 50.0, 100.0})
  {
    pcl::PointCloud<pcl::PointXYZ>::Ptr c (new pcl::PointCloud<pcl::PointXYZ>);
    addRing (*c, r, 5);
    c->push_back (pcl::PointXYZ (0.f, float (r), 0.f));  // lone point, 90 deg away
    const auto kept = run (c);
    EXPECT_EQ (kept, (pcl::Indices{1, 2, 3})) << "r " << r;
  }
}

TEST (DROR, RadiusFollowsHorizontalRangeNotHeight)
{
  // Points 4 alpha apart along a ring: outside SR = 3 r alpha at any range -> all removed.
  pcl::PointCloud<pcl::PointXYZ>::Ptr c (new pcl::PointCloud<pcl::PointXYZ>);
  for (int i = 0; i < 5; ++i)
  {
    const double a = i * 4 * kAlpha;
    c->push_back (pcl::PointXYZ (float (20 * std::cos (a)), float (20 * std::sin (a)), 0.f));
  }
  EXPECT_TRUE (run (c).empty ());
  // 2.5 alpha apart: inside SR -> the inner three kept.
  c->clear ();
  for (int i = 0; i < 5; ++i)
  {
    const double a = i * 2.5 * kAlpha;
    c->push_back (pcl::PointXYZ (float (20 * std::cos (a)), float (20 * std::sin (a)), 30.f));
  }
  // Height does not enter r_p: same answer 30 m above the sensor plane.
  EXPECT_EQ (run (c), (pcl::Indices{1, 2, 3}));
}

TEST (DROR, RangeFromSensorOriginAndOrientation)
{
  // A ring around a sensor at (100, -40, 7), rotated 90 deg about x (vertical mount): the same
  // decisions as around the origin.
  pcl::PointCloud<pcl::PointXYZ> local;
  addRing (local, 30.0, 5);
  local.push_back (pcl::PointXYZ (0.f, 30.f, 0.f));
  const Eigen::Quaternionf q (Eigen::AngleAxisf (float (M_PI / 2), Eigen::Vector3f::UnitX ()));
  const Eigen::Vector3f o (100.f, -40.f, 7.f);
  pcl::PointCloud<pcl::PointXYZ>::Ptr world (new pcl::PointCloud<pcl::PointXYZ>);
  for (const auto &p : local)
  {
    const Eigen::Vector3f w = q * p.getVector3fMap () + o;
    world->push_back (pcl::PointXYZ (w.x (), w.y (), w.z ()));
  }
  world->sensor_origin_ = Eigen::Vector4f (o.x (), o.y (), o.z (), 0.f);
  world->sensor_orientation_ = q;
  EXPECT_EQ (run (world), (pcl::Indices{1, 2, 3}));
  // Without the pose the ranges are wrong (~100 m): the radius is ~3x larger and the end points
  // find two neighbours, so all five ring points are kept.
  world->sensor_origin_ = Eigen::Vector4f::Zero ();
  world->sensor_orientation_ = Eigen::Quaternionf::Identity ();
  EXPECT_EQ (run (world), (pcl::Indices{0, 1, 2, 3, 4}));
}

TEST (DROR, MinRadiusNearTheSensor)
{
  // At 0.1 m, 3 r alpha = 1 mm; three points 1 cm apart survive only through SR_min = 4 cm.
  pcl::PointCloud<pcl::PointXYZ>::Ptr c (new pcl::PointCloud<pcl::PointXYZ>);
  for (int i = 0; i < 3; ++i)
    c->push_back (pcl::PointXYZ (0.1f, 0.01f * i, 0.f));
  EXPECT_EQ (run (c), (pcl::Indices{0, 1, 2}));
}

TEST (DROR, NegativeNonFiniteAndRemovedIndices)
{
  pcl::PointCloud<pcl::PointXYZ>::Ptr c (new pcl::PointCloud<pcl::PointXYZ>);
  addRing (*c, 10.0, 5);
  const float nan = std::numeric_limits<float>::quiet_NaN ();
  c->push_back (pcl::PointXYZ (nan, 0.f, 0.f));
  arcfilter::DROR<pcl::PointXYZ> f (true);
  f.setInputCloud (c);
  pcl::Indices kept;
  f.filter (kept);
  EXPECT_EQ (kept, (pcl::Indices{1, 2, 3}));
  EXPECT_EQ (*f.getRemovedIndices (), (pcl::Indices{0, 4, 5}));
  f.setNegative (true);
  f.filter (kept);
  EXPECT_EQ (kept, (pcl::Indices{0, 4}));  // the NaN point is never kept
  pcl::PointCloud<pcl::PointXYZ>::Ptr empty (new pcl::PointCloud<pcl::PointXYZ>);
  f.setInputCloud (empty);
  f.filter (kept);
  EXPECT_TRUE (kept.empty ());
}

TEST (DROR, LabelledTypeCompiles)
{
  pcl::PointCloud<arcfilter::PointXYZIL>::Ptr c (new pcl::PointCloud<arcfilter::PointXYZIL>);
  for (int i = 0; i < 5; ++i)
  {
    arcfilter::PointXYZIL p;
    p.x = float (10 * std::cos (i * 2 * kAlpha)); p.y = float (10 * std::sin (i * 2 * kAlpha)); p.z = 0.f;
    p.intensity = 1.f; p.label = 0;
    c->push_back (p);
  }
  arcfilter::DROR<arcfilter::PointXYZIL> f;
  f.setInputCloud (c);
  pcl::Indices kept;
  f.filter (kept);
  EXPECT_EQ (kept, (pcl::Indices{1, 2, 3}));
}
