#include <arcfilter/pipeline/registration_check.h>
#include <arcfilter/io/sequence_reader.h>

#include <cmath>
#include <random>

#include "test_utils.h"

using namespace arcfilter;
using arcfilter_test::sharedFrames;

namespace
{
  // A sensor at the origin in a courtyard: ground, four walls at 8-25 m, poles and boxes, sampled
  // on a spinning sensor's 16 rings at 0.2 deg, with 2 cm range noise.
  pcl::PointCloud<PointXYZIL>
  courtyard (const Eigen::Isometry3d &sensor, std::uint32_t seed, double phase_deg = 0.0)
  {
    std::mt19937 rng (seed);
    std::normal_distribution<double> noise (0.0, 0.02);
    pcl::PointCloud<PointXYZIL> cloud;
    // the world, as planes n.x = d, and vertical cylinders
    struct Plane { Eigen::Vector3d n; double d; };
    const std::vector<Plane> planes = {{{0, 0, 1}, -1.8}, {{1, 0, 0}, 12.0}, {{-1, 0, 0}, 9.0}, {{0, 1, 0}, 25.0}, {{0, -1, 0}, 8.0}};
    struct Pole { double x, y, r; };
    const std::vector<Pole> poles = {{4.0, 3.0, 0.3}, {-5.0, 2.0, 0.2}, {3.0, -4.0, 0.5}, {-2.0, -6.0, 0.25}, {6.0, 10.0, 0.4}};
    const Eigen::Vector3d o = sensor.translation ();
    for (int ring = 0; ring < 16; ++ring)
    {
      const double el = (-15.0 + 2.0 * ring) * M_PI / 180.0;
      for (int c = 0; c < 1800; ++c)
      {
        const double az = (0.2 * c + phase_deg) * M_PI / 180.0;
        const Eigen::Vector3d dir_s (std::cos (el) * std::cos (az), std::cos (el) * std::sin (az), std::sin (el));
        const Eigen::Vector3d dir = sensor.linear () * dir_s;
        double best = 100.0;
        for (const auto &p : planes)
        {
          const double den = p.n.dot (dir);
          if (std::abs (den) > 1e-9)
          {
            const double t = (p.d - p.n.dot (o)) / den;
            if (t > 0.5)
              best = std::min (best, t);
          }
        }
        for (const auto &p : poles)
        {
          // |(o + t dir - c)_xy| = r
          const double dx = o.x () - p.x, dy = o.y () - p.y;
          const double a = dir.x () * dir.x () + dir.y () * dir.y (), b = 2 * (dx * dir.x () + dy * dir.y ()),
                       cc = dx * dx + dy * dy - p.r * p.r;
          const double disc = b * b - 4 * a * cc;
          if (a > 1e-12 && disc >= 0)
          {
            const double t = (-b - std::sqrt (disc)) / (2 * a);
            if (t > 0.5)
              best = std::min (best, t);
          }
        }
        if (best >= 100.0)
          continue;
        const Eigen::Vector3d q = (best + noise (rng)) * dir_s;  // in the sensor frame
        PointXYZIL pt;
        pt.x = static_cast<float> (q.x ());
        pt.y = static_cast<float> (q.y ());
        pt.z = static_cast<float> (q.z ());
        pt.intensity = 50.f;
        pt.label = 0;
        cloud.push_back (pt);
      }
    }
    return cloud;
  }

  // Points of a sensor-frame cloud in one frame through pose \a pose (what the pipeline hands over).
  pcl::PointCloud<PointXYZIL>
  inFrame (const pcl::PointCloud<PointXYZIL> &sensor_cloud, const Eigen::Isometry3d &pose)
  {
    pcl::PointCloud<PointXYZIL> out = sensor_cloud;
    for (auto &p : out)
      p.getVector3fMap () = (pose * p.getVector3fMap ().cast<double> ()).cast<float> ();
    out.sensor_origin_.head<3> () = pose.translation ().cast<float> ();
    return out;
  }
}

Eigen::Isometry3d
pose (double x, double y, double yaw_deg)
{
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity ();
  t.linear () = Eigen::AngleAxisd (yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ ()).toRotationMatrix ();
  t.translation () = Eigen::Vector3d (x, y, 0.0);
  return t;
}

TEST (Misregistration, AStillSensorReadsStillAndAMovedOneReadsItsMotion)
{
  const Eigen::Isometry3d here = Eigen::Isometry3d::Identity ();
  const auto earlier = inFrame (courtyard (here, 1), here);
  // Still, but the next turn fires 0.07 deg later with fresh noise: no return lands where one did.
  {
    const auto m = measureMisregistration (earlier, inFrame (courtyard (here, 2, 0.07), here));
    ASSERT_TRUE (m.measured);
    EXPECT_LT (m.displacement_m, 0.05);
    EXPECT_LT (m.across_m, 0.02);
    EXPECT_GT (m.overlap, 0.95);
    EXPECT_EQ (judgeMotion (m, 0.1), RegistrationCheck::Verdict::Registered);
  }
  // Moved 0.3 m forward and 0.1 m sideways, the poses not told: the cloud is placed at the old pose.
  {
    const auto m = measureMisregistration (earlier, inFrame (courtyard (pose (0.3, 0.1, 0.0), 2, 0.07), here));
    ASSERT_TRUE (m.measured);
    EXPECT_NEAR (m.translation_m, std::hypot (0.3, 0.1), 0.03);
    EXPECT_NEAR (m.displacement_m, m.translation_m + 2.0 * m.median_range_m * std::sin (m.rotation_deg * M_PI / 360.0), 1e-9);
    // The walls move 0.3 and 0.1 m across (the ground, half the points, not at all): 0.2 m RMS.
    EXPECT_GT (m.across_m, 0.12);
    EXPECT_LT (m.across_m, m.translation_m);
    EXPECT_EQ (judgeMotion (m, 0.1), RegistrationCheck::Verdict::Unregistered);
    EXPECT_EQ (judgeMotion (m, 1.0), RegistrationCheck::Verdict::Registered);  // within what the memory tolerates
  }
  // Turned by 1.5 deg in place.
  {
    const auto m = measureMisregistration (earlier, inFrame (courtyard (pose (0.0, 0.0, 1.5), 2, 0.07), here));
    ASSERT_TRUE (m.measured);
    EXPECT_NEAR (m.rotation_deg, 1.5, 0.15);
    EXPECT_GT (m.displacement_m, 2.0 * m.median_range_m * std::sin (1.3 * M_PI / 360.0));
    EXPECT_EQ (judgeMotion (m, 0.1), RegistrationCheck::Verdict::Unregistered);
  }
  // Nothing in common: the later scan is of somewhere 60 m off.
  {
    auto far = inFrame (courtyard (here, 2), pose (60.0, 0.0, 0.0));
    const auto m = measureMisregistration (earlier, far);
    ASSERT_TRUE (m.measured);
    EXPECT_LT (m.overlap, 0.5);
    EXPECT_EQ (judgeMotion (m, 10.0), RegistrationCheck::Verdict::Unregistered);
  }
  // Too few points to tell.
  pcl::PointCloud<PointXYZIL> few;
  for (std::size_t i = 0; i < 150; ++i)
    few.push_back (earlier[i * 97]);
  few.sensor_origin_ = earlier.sensor_origin_;
  const auto m = measureMisregistration (earlier, few);
  EXPECT_FALSE (m.measured);
  EXPECT_EQ (judgeMotion (m, 0.1), RegistrationCheck::Verdict::Indeterminate);
}

// Real HDL-64E frames of a car at about 7 m/s: with identity poses the residual motion between two
// frames is the ground-truth step; with the ground-truth poses it is near nothing.
TEST (Misregistration, RealFramesGiveTheGroundTruthStep)
{
  const auto files = sharedFrames ("kitti00");
  if (files.size () < 6)
    GTEST_SKIP () << "../shared/data/kitti00 absent";
  for (const std::size_t j : {std::size_t (1), std::size_t (5)})
  {
    Scan a, b;
    SequenceReader::readFile (files[0], a);
    SequenceReader::readFile (files[j], b);
    const double step = (b.pose.t - a.pose.t).norm ();
    pcl::PointCloud<PointXYZIL> wa, wb;
    toWorldFrame (a, false, wa, a.pose.t);
    toWorldFrame (b, false, wb, a.pose.t);
    const auto given = measureMisregistration (wa, wb);
    ASSERT_TRUE (given.measured);
    EXPECT_LT (given.displacement_m, 0.1) << j;
    EXPECT_LT (given.across_m, 0.05) << j;
    a.pose = b.pose = Pose ();
    toWorldFrame (a, false, wa);
    toWorldFrame (b, false, wb);
    const auto identity = measureMisregistration (wa, wb);
    ASSERT_TRUE (identity.measured);
    EXPECT_GT (identity.displacement_m, 0.5) << j;
    EXPECT_GT (identity.across_m, 0.15) << j;
    if (j == 1)  // one step (0.67 m) is well within ICP's reach; five (3.6 m) along a street are not
      EXPECT_NEAR (identity.translation_m, step, 0.05);
  }
}

TEST (RegistrationCheck, IdentityPosesOfAMovingCarAreFoundAndGivenPosesAreNotChecked)
{
  const auto wads = sharedFrames ("wads36"), kitti = sharedFrames ("kitti00");
  if (wads.size () < 6 || kitti.size () < 6)
    GTEST_SKIP () << "../shared/data absent";
  auto tolerance = [] (double) { return 0.1; };
  auto check = [&tolerance] (const SequenceReader &reader) {
    Scan first;
    std::string bytes;
    reader.read (0, first, bytes);
    return checkRegistration (reader, first, false, Eigen::Vector3d::Zero (), 5, tolerance);
  };
  // WADS: identity VIEWPOINTs, a car driving in snow.
  SequenceReader w (wads);
  auto c = check (w);
  EXPECT_EQ (c.verdict, RegistrationCheck::Verdict::Unregistered);
  EXPECT_EQ (c.first, 0u);
  EXPECT_EQ (c.last, 1u);
  EXPECT_GT (c.motion.displacement_m, 0.5);
  EXPECT_EQ (c.checks, 1u);
  // KITTI's poses move: they are trusted, nothing is measured.
  SequenceReader k (kitti);
  c = check (k);
  EXPECT_EQ (c.verdict, RegistrationCheck::Verdict::NotChecked);
  EXPECT_EQ (c.checks, 0u);
  // The same frames given as the car's identity: found.
  std::vector<Pose> identity (kitti.size ());
  k.setPoses (identity);
  c = check (k);
  EXPECT_EQ (c.verdict, RegistrationCheck::Verdict::Unregistered);
  // One frame given again and again, as a sensor on a tripod sees the same scene.
  SequenceReader still (std::vector<std::filesystem::path> (6, kitti.front ()));
  c = check (still);
  EXPECT_EQ (c.verdict, RegistrationCheck::Verdict::Registered);
  EXPECT_EQ (c.checks, 2u);
  EXPECT_EQ (c.last, 5u);
}
