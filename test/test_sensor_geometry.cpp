#include <arcfilter/filters/sensor_geometry.h>
#include <arcfilter/io/sequence_reader.h>

#include <cmath>
#include <random>

#include "test_utils.h"

using namespace arcfilter;
using arcfilter_test::sharedFrames;

namespace
{
  constexpr double kDeg = M_PI / 180.0;

  // The return along unit direction \a d from a sensor at the origin of a box room (|x| <= 12,
  // -3 <= y <= 20, -1.5 <= z <= 6 m), its range off by \a noise.
  PointXYZIL
  roomReturn (const Eigen::Vector3d &d, double noise)
  {
    const double lo[3] = {-12.0, -3.0, -1.5}, hi[3] = {12.0, 20.0, 6.0};
    double t = 1e9;
    for (int k = 0; k < 3; ++k)
      if (d[k] > 1e-9)
        t = std::min (t, hi[k] / d[k]);
      else if (d[k] < -1e-9)
        t = std::min (t, lo[k] / d[k]);
    const Eigen::Vector3d p = (t + noise) * d;
    PointXYZIL q;
    q.x = static_cast<float> (p.x ());
    q.y = static_cast<float> (p.y ());
    q.z = static_cast<float> (p.z ());
    return q;
  }

  // A spinning sensor inside a box room 3-30 m across with a floor: rings at the given elevations,
  // firings every da_deg (starting at a random phase), each return dropped with probability
  // p_drop, 2 cm range noise; the sensor's spin axis is z of \a mount's frame, and the points are
  // given in the sensor frame rotated by \a mount (a sensor frame that is not the spin frame).
  pcl::PointCloud<PointXYZIL>
  spinningScan (const std::vector<double> &elevations_deg, double da_deg, const Eigen::Matrix3d &mount,
                std::uint32_t seed, double p_drop = 0.05)
  {
    std::mt19937 rng (seed);
    std::uniform_real_distribution<double> u01 (0.0, 1.0);
    std::normal_distribution<double> noise (0.0, 0.02);
    pcl::PointCloud<PointXYZIL> cloud;
    const double phase = u01 (rng) * da_deg;
    const int columns = static_cast<int> (std::lround (360.0 / da_deg));
    for (int c = 0; c < columns; ++c)
      for (const double e : elevations_deg)
      {
        if (u01 (rng) < p_drop)
          continue;
        const double az = (phase + c * da_deg) * kDeg, el = e * kDeg;
        const Eigen::Vector3d d = mount * Eigen::Vector3d (std::cos (el) * std::cos (az), std::cos (el) * std::sin (az), std::sin (el));
        cloud.push_back (roomReturn (d, noise (rng)));
      }
    return cloud;
  }

  std::vector<double>
  evenRings (int n, double lo, double step)
  {
    std::vector<double> e;
    for (int i = 0; i < n; ++i)
      e.push_back (lo + i * step);
    return e;
  }
}

namespace
{
  // A Risley-prism rosette (Livox Avia-like): two wedge deflections turning at unrelated rates,
  // 6 lasers side by side, 24k returns per 0.1 s; looking along x at the box room.
  pcl::PointCloud<PointXYZIL>
  rosetteScan (std::uint32_t seed, double t0)
  {
    std::mt19937 rng (seed);
    std::normal_distribution<double> noise (0.0, 0.02);
    pcl::PointCloud<PointXYZIL> cloud;
    const int n = 24000;
    for (int i = 0; i < n; ++i)
    {
      const double t = t0 + 0.1 * i / n;
      const int laser = i % 6;
      const double a1 = 2 * M_PI * 97.3 * t, a2 = -2 * M_PI * 61.9 * t + 0.7;
      const double h = 17.5 * (std::cos (a1) + std::cos (a2)) + 0.3 * (laser - 2.5);
      const double v = 17.5 * (std::sin (a1) + std::sin (a2)) + 0.1 * laser;
      const Eigen::Vector3d d = Eigen::Vector3d (1.0, std::tan (h * kDeg), std::tan (v * kDeg)).normalized ();
      cloud.push_back (roomReturn (d, noise (rng)));
    }
    return cloud;
  }
}

void
expectRings (const SensorGeometry &g, double da, double de, const Eigen::Vector3d &axis, const char *what)
{
  SCOPED_TRACE (what);
  ASSERT_TRUE (g.measured) << g.why;
  EXPECT_EQ (g.pattern, "rings") << g.why;
  EXPECT_NEAR (g.azimuth_step_deg, da, 0.01 * da);
  EXPECT_NEAR (g.ring_spacing_deg, de, 0.01 * de);
  EXPECT_LT (std::acos (std::min (1.0, std::abs (g.spin_axis.dot (axis)))) / kDeg, 0.1);
  EXPECT_GE (g.spin_axis.z (), 0.0);
}

// Synthetic spinning sensors whose every parameter is known: the steps and the axis come back,
// whatever the frame the points are given in.
TEST (SensorGeometry, SpinningSensorsGiveTheirStepsAndSpinAxis)
{
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity ();
  expectRings (measureSensorGeometry (spinningScan (evenRings (16, -15, 2), 0.2, I, 1)), 0.2, 2.0, Eigen::Vector3d::UnitZ (), "VLP-16");
  expectRings (measureSensorGeometry (spinningScan (evenRings (32, -25, 1.33), 0.1, I, 2)), 0.1, 1.33, Eigen::Vector3d::UnitZ (),
               "32 lasers, 1.33 deg, 0.1 deg");
  // On its side: the spin axis is the frame's y (or -y), and half of each turn sees the room's far wall.
  const Eigen::Matrix3d side = Eigen::AngleAxisd (M_PI / 2, Eigen::Vector3d::UnitX ()).toRotationMatrix ();
  expectRings (measureSensorGeometry (spinningScan (evenRings (16, -15, 2), 0.4, side, 3)), 0.4, 2.0, side.col (2), "on its side");
  const Eigen::Matrix3d tilt = Eigen::AngleAxisd (20 * kDeg, Eigen::Vector3d::UnitY ()).toRotationMatrix ();
  expectRings (measureSensorGeometry (spinningScan (evenRings (64, -24.9, 0.42), 0.18, tilt, 4)), 0.18, 0.42, tilt.col (2),
               "64 lasers, tilted 20 deg");
  // Upside down: the axis is reported with z >= 0, the same line.
  const Eigen::Matrix3d inverted = Eigen::AngleAxisd (M_PI, Eigen::Vector3d::UnitX ()).toRotationMatrix ();
  expectRings (measureSensorGeometry (spinningScan (evenRings (16, -15, 2), 0.2, inverted, 5)), 0.2, 2.0, Eigen::Vector3d::UnitZ (),
               "inverted");
  // A third of the returns dropped, and another third doubled by a second return 1 m behind.
  auto cloud = spinningScan (evenRings (16, -15, 2), 0.2, I, 6, 0.33);
  const std::size_t n = cloud.size ();
  for (std::size_t i = 0; i < n; i += 3)
  {
    PointXYZIL q = cloud[i];
    q.getVector3fMap () *= (q.getVector3fMap ().norm () + 1.0f) / q.getVector3fMap ().norm ();
    cloud.push_back (q);
  }
  expectRings (measureSensorGeometry (cloud), 0.2, 2.0, Eigen::Vector3d::UnitZ (), "dropouts and second returns");
  // Steps the simulated sensors do not have: a coarse azimuth step wider than the ring spacing with
  // nearly half the returns dropped at random (a game-engine lidar's default: 32 lasers over 40
  // deg, 175 firings a turn), a 90 deg field of 128 lasers, and 32 lasers 1 deg apart.
  expectRings (measureSensorGeometry (spinningScan (evenRings (32, -30, 40.0 / 31), 360.0 / 175, I, 8, 0.45)), 360.0 / 175,
               40.0 / 31, Eigen::Vector3d::UnitZ (), "azimuth step wider than the ring spacing, 45 % dropped");
  expectRings (measureSensorGeometry (spinningScan (evenRings (128, -45, 90.0 / 127), 360.0 / 2048, I, 9)), 360.0 / 2048,
               90.0 / 127, Eigen::Vector3d::UnitZ (), "128 lasers over 90 deg");
  expectRings (measureSensorGeometry (spinningScan (evenRings (32, -16, 1.0), 0.18, I, 10)), 0.18, 1.0, Eigen::Vector3d::UnitZ (),
               "32 lasers 1 deg apart");
  // Wide fields: 128 lasers over 105.2 deg (a Hesai QT128's), and 32 over -55..+15 deg (a
  // RoboSense Helios-32's).
  expectRings (measureSensorGeometry (spinningScan (evenRings (128, -52.6, 105.2 / 127), 0.4, I, 11)), 0.4, 105.2 / 127,
               Eigen::Vector3d::UnitZ (), "128 lasers over 105.2 deg");
  expectRings (measureSensorGeometry (spinningScan (evenRings (32, -55, 70.0 / 31), 0.2, I, 12)), 0.2, 70.0 / 31,
               Eigen::Vector3d::UnitZ (), "32 lasers over -55..+15 deg");
  // A dome: 32 rings from the plane across the axis up to 87 deg (a RoboSense Bpearl's hemisphere),
  // upright and on its side.
  expectRings (measureSensorGeometry (spinningScan (evenRings (32, 0, 87.0 / 31), 0.4, I, 13)), 0.4, 87.0 / 31,
               Eigen::Vector3d::UnitZ (), "a dome");
  expectRings (measureSensorGeometry (spinningScan (evenRings (32, 0, 87.0 / 31), 0.4, side, 14)), 0.4, 87.0 / 31, side.col (2),
               "a dome on its side");
}

// An upright VLP-32C flown high: its lowest ring reaches the ground over half of its turn, the
// rings below the horizon only over a tower on one side. The least moment of such returns is
// 20-30 deg off the spin axis, too far for the rounds that set it right; the chords to the nearest
// returns, which run along the rings, seed it instead.
TEST (SensorGeometry, ASweepSeenOverPartOfItsTurnGivesItsRings)
{
  const std::vector<double> vlp32c = {-25, -15.639, -11.31, -8.843, -7.254, -6.148, -5.333, -4.667, -4, -3.667, -3.333,
                                      -3, -2.667, -2.333, -2, -1.667, -1.333, -1, -0.667, -0.333, 0, 0.333, 0.667, 1,
                                      1.333, 1.667, 2.333, 3.333, 4.667, 7, 10.333, 15};
  for (const double low : {120.0, 180.0})
    for (const double high : {20.0, 40.0})
    {
      SCOPED_TRACE ("lowest ring over " + std::to_string (low) + " deg, the others over " + std::to_string (high));
      pcl::PointCloud<PointXYZIL> part;
      for (const auto &p : spinningScan (vlp32c, 0.2, Eigen::Matrix3d::Identity (), 15))
      {
        const double az = std::atan2 (p.y, p.x) / kDeg, el = std::atan2 (p.z, std::hypot (p.x, p.y)) / kDeg;
        if (az >= 0.0 && ((el < -20.0 && az <= low) || (el < 0.0 && az <= high)))
          part.push_back (p);
      }
      const SensorGeometry g = measureSensorGeometry (part);
      ASSERT_TRUE (g.measured) << g.why;
      EXPECT_EQ (g.pattern, "rings") << g.why;
      EXPECT_NEAR (g.azimuth_step_deg, 0.2, 0.002);
      EXPECT_LT (std::acos (std::min (1.0, std::abs (g.spin_axis.z ()))) / kDeg, 0.1);
    }
}

TEST (SensorGeometry, AnUnevenRingTableGivesItsGapAtEachElevation)
{
  // Dense rings 0.5 deg apart at the horizon, 3 deg apart below them and 4 deg above (a VLP-32C's
  // shape); each ring 0.1 deg above the lower edge of its half-degree bin.
  std::vector<double> rings = evenRings (5, -19.9, 3.0);  // -19.9 .. -7.9
  for (double e : evenRings (21, -4.9, 0.5))               // -4.9 .. 5.1
    rings.push_back (e);
  rings.push_back (9.1);
  rings.push_back (13.1);
  const auto g = measureSensorGeometry (spinningScan (rings, 0.2, Eigen::Matrix3d::Identity (), 7));
  ASSERT_EQ (g.pattern, "rings") << g.why;
  ASSERT_EQ (g.ring_gaps_deg.size (), rings.size ());
  for (const auto &e : g.ring_gaps_deg)
  {
    // The ring in this entry's bin, and the gap to its nearest ring.
    const auto ring = std::min_element (rings.begin (), rings.end (), [&] (double a, double b) {
      return std::abs (a - e.first) < std::abs (b - e.first);
    });
    double gap = 1e9;
    for (double other : rings)
      if (&other != &*ring && other != *ring)
        gap = std::min (gap, std::abs (other - *ring));
    EXPECT_NEAR (e.first, *ring + 0.15, 1e-9);
    EXPECT_NEAR (e.second, gap, 0.02 * gap) << "ring at " << *ring;
  }
}

// Patterns without rings are not taken for rings; their spacing is still measured.
TEST (SensorGeometry, PatternsWithoutRingsGetNoRings)
{
  auto g = measureSensorGeometry (rosetteScan (1, 0.0));
  ASSERT_TRUE (g.measured);
  EXPECT_EQ (g.pattern, "no rings");
  EXPECT_GT (g.spacing_deg, 0.05);
  EXPECT_LT (g.spacing_deg, 1.0);
  // Directions scattered over a 360 x 59 deg band (a Mid-360's field, a new set every frame): a
  // band about an axis, but no ring in it.
  std::mt19937 rng (5);
  std::uniform_real_distribution<double> az (0, 2 * M_PI), sel (std::sin (-7 * kDeg), std::sin (52 * kDeg));
  pcl::PointCloud<PointXYZIL> c;
  for (int i = 0; i < 20000; ++i)
  {
    const double a = az (rng), e = std::asin (sel (rng));
    PointXYZIL q;
    q.x = static_cast<float> (10 * std::cos (e) * std::cos (a));
    q.y = static_cast<float> (10 * std::cos (e) * std::sin (a));
    q.z = static_cast<float> (10 * std::sin (e));
    c.push_back (q);
  }
  g = measureSensorGeometry (c);
  ASSERT_TRUE (g.measured);
  EXPECT_EQ (g.pattern, "no rings");
  // the share expected by chance for six neighbours in random directions, 0.32
  EXPECT_NEAR (g.along_ring_share, 1.0 - std::pow (1.0 - 2.0 * std::atan (0.1) / M_PI, 6), 0.05);
  // Expected spacing of 20000 random directions over the band's solid angle: the mean nearest
  // neighbour distance of a 2-D Poisson process is 1 / (2 sqrt(density)); the median is 0.94 of it.
  const double omega = 2 * M_PI * (std::sin (52 * kDeg) - std::sin (-7 * kDeg));
  EXPECT_NEAR (g.spacing_deg * kDeg, 0.94 * 0.5 / std::sqrt (20000 / omega), 0.1 * 0.5 / std::sqrt (20000 / omega));
  // Too few returns: not measured.
  pcl::PointCloud<PointXYZIL> few (c);
  few.resize (500);
  EXPECT_FALSE (measureSensorGeometry (few).measured);
}

// Real frames: KITTI's HDL-64E (64 lasers in two blocks, 1/3 and 1/2 deg apart, 10 Hz) and WADS's
// Velodyne (0.2 deg along its rings at 10 Hz).
TEST (SensorGeometry, RealFramesGiveTheirSensors)
{
  const auto kitti = sharedFrames ("kitti00"), wads = sharedFrames ("wads36");
  if (kitti.empty () || wads.empty ())
    GTEST_SKIP () << "../shared/data absent";
  Scan s;
  SequenceReader::readFile (kitti[0], s);
  auto g = measureSensorGeometry (*s.points);
  EXPECT_EQ (g.pattern, "rings") << g.why;
  EXPECT_NEAR (g.azimuth_step_deg, 0.175, 0.005);  // nominal 0.18 deg at 10 Hz (about 2000 firings per laser per turn)
  EXPECT_GT (g.ring_spacing_p10_deg, 0.2);          // the upper block's 1/3 deg ...
  EXPECT_LT (g.ring_spacing_p10_deg, 1.0 / 3.0 + 0.01);
  EXPECT_GT (g.ring_spacing_p90_deg, 0.45);         // ... and the lower block's 1/2 deg
  EXPECT_LT (g.ring_spacing_p90_deg, 0.6);
  EXPECT_LT (g.tilt_deg, 0.5);
  SequenceReader::readFile (wads[0], s);
  g = measureSensorGeometry (*s.points);
  EXPECT_EQ (g.pattern, "rings") << g.why;
  EXPECT_NEAR (g.azimuth_step_deg, 0.2, 0.002);
  EXPECT_LT (g.tilt_deg, 0.5);
}
