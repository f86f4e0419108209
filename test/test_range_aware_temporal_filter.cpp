// Range-aware temporal filter: one hand-built case with a known answer per rule.
#include <arcfilter/point_types.h>
#include <arcfilter/filters/filter_factory.h>
#include <arcfilter/filters/range_aware_temporal_filter.h>

#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <pcl/point_types.h>

#include "test_utils.h"

namespace
{
  using Cloud = pcl::PointCloud<pcl::PointXYZ>;
  using Filter = arcfilter::RangeAwareTemporalFilter<pcl::PointXYZ>;
  const double kDeg = M_PI / 180.0;

  pcl::PointXYZ
  polar (double r, double az_deg, double z = 0.0)
  {
    return pcl::PointXYZ (float (r * std::cos (az_deg * kDeg)), float (r * std::sin (az_deg * kDeg)), float (z));
  }

  // A horizontal ring segment: one return every azimuth step (0.2 deg) from az0 to az1.
  void
  wall (Cloud &c, double r, double az0, double az1)
  {
    for (double a = az0; a <= az1 + 1e-9; a += 0.2)
      c.push_back (polar (r, a));
  }

  template <typename F, typename C> pcl::Indices
  step (F &f, const C &c)
  {
    typename C::Ptr p (new C (c));
    f.setInputCloud (p);
    pcl::Indices kept;
    f.filter (kept);
    return kept;
  }

  bool
  has (const pcl::Indices &v, int i)
  {
    return std::find (v.begin (), v.end (), i) != v.end ();
  }
}

TEST (RangeAwareTemporalFilter, R1SupportRadiusGrowsWithRange)
{
  Filter f;
  f.setSupport (true, 3.0, 0.1, 1);
  // R(rho) = max(0.1, 3 rho 0.2 deg): 0.1 m at 5 m, 0.524 m at 50 m.
  EXPECT_NEAR (f.supportRadius (50.0), 3 * 50 * 0.2 * kDeg, 1e-12);
  EXPECT_DOUBLE_EQ (f.supportRadius (5.0), 0.1);
  // A ring segment at 35 m (returns 0.12 m apart) is kept on its first scan; a lone point at
  // 20 m is removed. The same segment with every other return missing (0.24 m apart) is still
  // supported; a fixed 0.1 m radius would not support it.
  Cloud c;
  wall (c, 35.0, 0.0, 2.0);
  c.push_back (polar (20.0, 90.0));
  const auto kept = step (f, c);
  EXPECT_EQ (kept.size (), c.size () - 1);
  EXPECT_FALSE (has (kept, int (c.size ()) - 1));
  Cloud sparse;
  for (double a = 0.0; a <= 2.0 + 1e-9; a += 0.4)
    sparse.push_back (polar (35.0, a, 5.0));
  Filter g;
  g.setSupport (true, 3.0, 0.1, 1);
  EXPECT_EQ (step (g, sparse).size (), sparse.size ());
}

TEST (RangeAwareTemporalFilter, TheScanRateTurnsSecondsIntoScans)
{
  // tau_persist = 0.5 s is 5 scans at 10 Hz and 10 at 20 Hz: pcd_filter --scan-rate reaches ratf.
  for (const double rate : {10.0, 20.0, 5.0})
  {
    arcfilter::FilterConfig c;
    c.scan_rate = rate;
    const auto f = std::dynamic_pointer_cast<arcfilter::RangeAwareTemporalFilter<arcfilter::PointXYZIL> > (arcfilter::makeFilter (c));
    ASSERT_TRUE (f);
    EXPECT_DOUBLE_EQ (f->getSensor ().scan_rate, rate);
    EXPECT_EQ (f->persistenceScans (), static_cast<std::uint32_t> (std::ceil (0.5 * rate - 1e-9)));
  }
  arcfilter::FilterConfig bad;
  bad.scan_rate = 0.0;
  EXPECT_THROW (arcfilter::makeFilter (bad), std::invalid_argument);
}

TEST (RangeAwareTemporalFilter, R1OwnEarlierReturnsDoNotSupportAnArc)
{
  // An arc particle at one place for 4 scans (0.4 s, the longest arc lifetime) is removed every
  // time: only points of the same scan support.
  Filter f;
  for (int s = 0; s < 4; ++s)
  {
    Cloud c;
    c.push_back (polar (15.0, 30.0, 2.0 + 0.01 * s));
    EXPECT_TRUE (step (f, c).empty ()) << "scan " << s;
  }
}

TEST (RangeAwareTemporalFilter, R3ConfirmsAfterThePersistenceSpanR2KeepsAfterwards)
{
  // A lone return (a thin wire hit now and then) at 20 m in scans 0, 2 and 5..7, P = 5 scans
  // (0.5 s at 10 Hz): removed at 0 and 2, kept at 5 (confirmation), then kept (persistence).
  Filter f;
  EXPECT_EQ (f.persistenceScans (), 5u);
  const pcl::PointXYZ wire = polar (20.0, 45.0, 3.0);
  Cloud empty_scan, one;
  one.push_back (wire);
  EXPECT_TRUE (step (f, one).empty ());               // 0
  step (f, empty_scan);                                // 1
  EXPECT_TRUE (step (f, one).empty ());               // 2
  step (f, empty_scan);                                // 3
  step (f, empty_scan);                                // 4
  EXPECT_EQ (step (f, one), (pcl::Indices{0}));       // 5: confirmed
  EXPECT_EQ (f.getLastReasons ()[0], Filter::Confirmed);
  EXPECT_EQ (f.confirmedVoxels (), 1u);
  EXPECT_EQ (step (f, one), (pcl::Indices{0}));       // 6: persistent
  EXPECT_EQ (f.getLastReasons ()[0], Filter::Persistent);

  // Without R3 nothing confirms: removed every time.
  Filter g;
  g.setConfirmation (false);
  for (int s = 0; s < 8; ++s)
    EXPECT_TRUE (step (g, one).empty ());
}

TEST (RangeAwareTemporalFilter, R3ConfirmsAcrossAVoxelFaceWithinTheSamplingStep)
{
  // A lone static return at 20 m (R(20 m) = 3 * 20 m * 0.2 deg = 0.21 m) that wanders across a
  // voxel face: 0.05 m before it at scan 0, 0.05 m past it at scan 5 (P = 5). Its own voxel was
  // never seen before, but the neighbour's first observation is P scans old and 0.05 m away:
  // kept (Confirmed). A return 0.5 m past the face (beyond R) is not; nor is a particle that
  // lives 4 scans (< P) crossing the face; nor anything with R3 off.
  const pcl::PointXYZ base = polar (20.0, 45.0, 3.0);
  const float x0 = std::floor (base.x) + 1.f;  // a voxel face at 1 m
  auto at = [&] (float x) { Cloud c; c.push_back (pcl::PointXYZ (x, base.y, base.z)); return c; };
  const Cloud empty_scan;
  for (float past : {0.05f, 0.5f})
    for (bool on : {true, false})
    {
      Filter f;
      f.setConfirmation (on);
      EXPECT_TRUE (step (f, at (x0 - 0.05f)).empty ());
      for (int s = 1; s < 5; ++s)
        step (f, empty_scan);
      const auto kept = step (f, at (x0 + past));
      if (on && past < 0.1f)
      {
        EXPECT_EQ (kept, (pcl::Indices{0}));
        EXPECT_EQ (f.getLastReasons ()[0], Filter::Confirmed);
        EXPECT_EQ (f.confirmedVoxels (), 1u);
      }
      else
        EXPECT_TRUE (kept.empty ()) << "past " << past << " on " << on;
    }
  Filter g;
  for (int s = 0; s < 4; ++s)
    EXPECT_TRUE (step (g, at (s % 2 ? x0 + 0.05f : x0 - 0.05f)).empty ()) << "scan " << s;
}

TEST (RangeAwareTemporalFilter, R6ConfirmedStructureSupportsItsNeighbourhood)
{
  // The wire's voxel is confirmed at scan 5 (as above). Scan 6 holds three lone returns: N in the
  // next voxel along x, 0.9 m from the wire's return; C 1.4 m from the return but 0.55 m from the
  // confirmed voxel's cell (an arc beside a conductor); F 2.5 m beyond the return. N extends known
  // structure and is kept (R6); C and F float in free air and are removed.
  const pcl::PointXYZ wire = polar (20.0, 45.0, 3.0);  // x = 14.14: the voxel spans [14, 15) at 1 m
  const float x0 = std::floor (wire.x);
  ASSERT_LT (wire.x - x0, 0.5f);
  Cloud one, empty_scan, later;
  one.push_back (wire);
  later.push_back (pcl::PointXYZ (wire.x + 0.9f, wire.y, wire.z));         // N
  later.push_back (pcl::PointXYZ (wire.x, wire.y + 1.4f, wire.z));         // C
  later.push_back (pcl::PointXYZ (wire.x + 2.5f, wire.y, wire.z));         // F
  ASSERT_NE (std::floor (later[0].x), x0);
  ASSERT_LT (std::ceil (wire.y) - wire.y, 0.9f);                           // C's cell is the next along y
  for (bool on : {true, false})
  {
    Filter f;
    f.setMapSupport (on);
    step (f, one);
    for (int s = 1; s < 5; ++s)
      step (f, empty_scan);
    EXPECT_EQ (step (f, one), (pcl::Indices{0}));
    ASSERT_EQ (f.confirmedVoxels (), 1u);
    const auto kept = step (f, later);
    if (on)
    {
      EXPECT_EQ (kept, (pcl::Indices{0}));
      EXPECT_EQ (f.getLastReasons ()[0], Filter::Adjacent);
      EXPECT_EQ (f.getLastReasons ()[1], Filter::Unsupported);
      EXPECT_EQ (f.getLastReasons ()[2], Filter::Unsupported);
    }
    else
      EXPECT_TRUE (kept.empty ());
  }
  // An unconfirmed neighbour (an arc's own earlier return) supports nothing. R10 off: these
  // returns march 0.6 m per scan along a line, which is a track.
  Filter g;
  g.setTrackSupport (false);
  for (int s = 0; s < 4; ++s)
  {
    Cloud c;
    c.push_back (pcl::PointXYZ (x0 + 0.5f + 0.6f * s, wire.y, wire.z));
    EXPECT_TRUE (step (g, c).empty ()) << "scan " << s;
  }
}

TEST (RangeAwareTemporalFilter, R6KeepsAReturnOnTheStructuresShapeNotBesideIt)
{
  // Two structures confirmed over scans 0-5, 20 m from the sensor: a wire along y (4 returns
  // 0.2 m apart, a line) and a flat patch (4 x 4 returns, a plane). Scan 6 holds four lone returns,
  // each 0.6 m from a structure's returns (within r_v, so R6 without its shape test keeps all):
  //   A on the wire's line, past its last return;   B beside the wire, across it (an arc);
  //   D in the patch's plane, past its edge;         E above the patch.
  // With the shape test A and D are kept and B and E removed. The scene sits 4000 m from the
  // world origin too, where float E[x^2] - m^2 is off by several m^2 (rounding) on these returns.
  for (const float ox : {0.f, 4000.f})
  {
    auto at = [&] (float x, float y, float z) { return pcl::PointXYZ (ox + x, y, z); };
    Cloud structure;
    for (int i = 0; i < 4; ++i)
      structure.push_back (at (20.5f, 0.1f + 0.2f * i, 3.5f));  // the wire, voxel (20, 0, 3)
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j)
        structure.push_back (at (20.1f + 0.2f * i, 6.1f + 0.2f * j, 0.5f));  // the patch, voxel (20, 6, 0)
    Cloud lone;
    lone.push_back (at (20.5f, 1.3f, 3.5f));   // A: 0.6 m past the wire's end, on its line
    lone.push_back (at (21.1f, 0.4f, 3.5f));   // B: 0.6 m beside the wire
    lone.push_back (at (21.3f, 6.4f, 0.5f));   // D: 0.6 m past the patch's edge, in its plane
    lone.push_back (at (20.4f, 6.4f, 1.1f));   // E: 0.6 m above the patch
    for (auto *c : {&structure, &lone})
      c->sensor_origin_ = Eigen::Vector4f (ox, 0.f, 0.f, 0.f);
    for (bool shape : {true, false})
    {
      Filter f;
      f.setMapSupportShape (shape);
      EXPECT_TRUE (f.getMapSupportShape () == shape);
      for (int s = 0; s <= 5; ++s)
        EXPECT_EQ (step (f, structure).size (), structure.size ()) << "scan " << s;  // R1, then R3
      ASSERT_EQ (f.confirmedVoxels (), 2u);
      const auto kept = step (f, lone);
      if (shape)
      {
        EXPECT_EQ (kept, (pcl::Indices{0, 2})) << "origin x " << ox;
        EXPECT_EQ (f.getLastReasons ()[1], Filter::Unsupported);
        EXPECT_EQ (f.getLastReasons ()[3], Filter::Unsupported);
      }
      else
        EXPECT_EQ (kept, (pcl::Indices{0, 1, 2, 3})) << "origin x " << ox;
      EXPECT_EQ (f.getLastReasons ()[0], Filter::Adjacent);
      EXPECT_EQ (f.getLastReasons ()[2], Filter::Adjacent);
    }
  }
}

TEST (RangeAwareTemporalFilter, R6ExtendsAConfirmedWireAlongItsLineToTheNextRingCrossing)
{
  // A wire along y 31 m from the sensor, confirmed in voxel (30, 0, 3) over scans 0-5 (five returns
  // 0.2 m apart), and a patch confirmed in voxel (30, 10, 3) (4 x 4 returns in the plane x = 30.5).
  // Then one lone return per filter, in a scan of its own. At 31 m the next ring crossing of a wire
  // at 30 deg to the scan lines is 2 rho dE = 2.2 m on, and R6 extends a line up to 2 kappa rho dE
  // = 6.5 m (dE 2 deg), within half R(rho) = 0.16 m across:
  //   A on the wire's line 3.1 m past its last return (beyond the 1 m that R6 reaches): kept;
  //   B 0.1 m beside the line there: kept;   C 0.3 m beside it (an arc by the conductor): removed;
  //   D on the line 7.1 m past its end: removed;
  //   E in the patch's plane 3.1 m past its edge (a plane is not a line): removed.
  // R6 off, or a sensor without rings (no ring crossings to bridge), keeps none of them.
  Cloud structure;
  for (int i = 0; i < 5; ++i)
    structure.push_back (pcl::PointXYZ (30.5f, 0.1f + 0.2f * i, 3.5f));
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      structure.push_back (pcl::PointXYZ (30.5f, 10.1f + 0.2f * i, 3.1f + 0.2f * j));
  const pcl::PointXYZ probes[] = {{30.5f, 4.0f, 3.5f}, {30.5f, 4.0f, 3.6f}, {30.5f, 4.0f, 3.8f}, {30.5f, 8.0f, 3.5f}, {30.5f, 13.8f, 3.5f}};
  const bool kept_by_line[] = {true, true, false, false, false};
  for (int k = 0; k < 5; ++k)
    for (int variant = 0; variant < 3; ++variant)  // as is, R6 off, no rings
    {
      SCOPED_TRACE (std::string (1, char ('A' + k)) + " variant " + std::to_string (variant));
      Filter f;
      f.setMapSupport (variant != 1);
      if (variant == 2)
      {
        auto sensor = f.getSensor ();
        sensor.rings = false;
        f.setSensor (sensor);
      }
      for (int s = 0; s <= 5; ++s)
        ASSERT_EQ (step (f, structure).size (), structure.size ()) << "scan " << s;
      ASSERT_EQ (f.confirmedVoxels (), 2u);
      Cloud lone;
      lone.push_back (probes[k]);
      const auto kept = step (f, lone);
      if (kept_by_line[k] && variant == 0)
      {
        EXPECT_EQ (kept, (pcl::Indices{0}));
        EXPECT_EQ (f.getLastReasons ()[0], Filter::Adjacent);
      }
      else
      {
        EXPECT_TRUE (kept.empty ());
        EXPECT_EQ (f.getLastReasons ()[0], Filter::Unsupported);
      }
    }
}

TEST (RangeAwareTemporalFilter, R3ForgetsAfterTauForget)
{
  // Two lone returns 6 s apart (longer than tau_forget = 5 s): no confirmation.
  Filter f;
  Cloud empty_scan, one;
  one.push_back (polar (20.0, 45.0, 3.0));
  EXPECT_TRUE (step (f, one).empty ());
  for (int s = 1; s < 60; ++s)
    step (f, empty_scan);
  EXPECT_TRUE (step (f, one).empty ());
  EXPECT_EQ (f.confirmedVoxels (), 0u);
}

TEST (RangeAwareTemporalFilter, R5BeyondArcReachIsKept)
{
  Filter f;
  Cloud c;
  c.push_back (polar (39.0, 10.0, 1.0));  // inside the 40 m reach: removed
  c.push_back (polar (60.0, 80.0, 1.0));  // beyond: kept
  EXPECT_EQ (step (f, c), (pcl::Indices{1}));
  EXPECT_EQ (f.getLastReasons ()[1], Filter::BeyondReach);
  Filter g;
  g.setArcReach (false);
  EXPECT_TRUE (step (g, c).empty ());
}

TEST (RangeAwareTemporalFilter, R4RaysThatPassedThroughVetoANewCluster)
{
  // Scans 0 and 1: a wall at 30 m, azimuth 0-10 deg. Scan 2: the wall plus a two-return cluster
  // at 15 m, azimuth 5 deg (in-scan support). Both earlier scans' 5 deg rays returned from 30 m:
  // they passed through the cluster's location, so the cluster is removed (2 passes, no hit).
  Filter f;
  EXPECT_FALSE (f.getFreeSpace ());  // opt-in
  f.setFreeSpace (true);
  Cloud w;
  wall (w, 30.0, 0.0, 10.0);
  step (f, w);
  step (f, w);
  Cloud c = w;
  c.push_back (polar (15.0, 5.0));
  c.push_back (polar (15.05, 5.0));
  const auto kept = step (f, c);
  EXPECT_EQ (kept.size (), w.size ());
  EXPECT_EQ (f.getLastReasons ()[w.size ()], Filter::Vetoed);
  int pass, hit;
  f.freeSpaceVotes (polar (15.0, 5.0).getVector3fMap (), pass, hit);
  EXPECT_EQ (pass, 2);  // scans 0 and 1
  EXPECT_EQ (hit, 1);   // scan 2, stored now, holds the cluster itself
  // A ray a ring spacing away does not cover the point: no vote for a point 1 deg above.
  f.freeSpaceVotes (polar (15.0, 5.0, 15.0 * std::tan (1.0 * kDeg)).getVector3fMap (), pass, hit);
  EXPECT_EQ (pass + hit, 0);
  // Nor does a beam half an azimuth step away: at 25 m, 0.1 deg (1.75 mrad) is outside the beam's
  // footprint (divergence / 2 + aperture / range = 1.70 mrad); the gap between beams is not beam.
  f.freeSpaceVotes (polar (25.0, 5.1).getVector3fMap (), pass, hit);
  EXPECT_EQ (pass + hit, 0);
  f.freeSpaceVotes (polar (25.0, 5.0).getVector3fMap (), pass, hit);
  EXPECT_GE (pass, 2);  // on the beam: the wall's rays passed through it
  EXPECT_EQ (hit, 0);

  // Without R4 the cluster is kept (supported); with no wall behind it, too.
  Filter g;
  g.setFreeSpace (false);
  step (g, w);
  step (g, w);
  EXPECT_EQ (step (g, c).size (), c.size ());
  Filter h;
  Cloud alone;
  alone.push_back (polar (15.0, 5.0));
  alone.push_back (polar (15.05, 5.0));
  step (h, Cloud ());
  EXPECT_EQ (step (h, alone).size (), 2u);
}

TEST (RangeAwareTemporalFilter, WorldFrameUsesTheSensorPose)
{
  // The R5 case seen from a sensor at (500, 200, 30), rotated 90 deg about x (vertical mount).
  Filter f;
  const Eigen::Quaternionf q (Eigen::AngleAxisf (float (M_PI / 2), Eigen::Vector3f::UnitX ()));
  const Eigen::Vector3f o (500.f, 200.f, 30.f);
  Cloud::Ptr c (new Cloud);
  for (const auto &p : {polar (39.0, 10.0, 1.0), polar (60.0, 80.0, 1.0)})
  {
    const Eigen::Vector3f wpt = q * p.getVector3fMap () + o;
    c->push_back (pcl::PointXYZ (wpt.x (), wpt.y (), wpt.z ()));
  }
  c->sensor_origin_ = Eigen::Vector4f (o.x (), o.y (), o.z (), 0.f);
  c->sensor_orientation_ = q;
  f.setInputCloud (c);
  pcl::Indices kept;
  f.filter (kept);
  EXPECT_EQ (kept, (pcl::Indices{1}));
}

TEST (RangeAwareTemporalFilter, NonFiniteNegativeAndDeterminism)
{
  Cloud c;
  wall (c, 35.0, 0.0, 1.0);
  c.push_back (pcl::PointXYZ (std::numeric_limits<float>::quiet_NaN (), 0.f, 0.f));
  c.push_back (polar (20.0, 90.0));
  Filter f (true);
  f.setNegative (true);
  const auto kept = step (f, c);
  EXPECT_EQ (kept, (pcl::Indices{int (c.size ()) - 1}));  // only the lone point; NaN never kept
  Filter a, b;
  for (int s = 0; s < 3; ++s)
    EXPECT_EQ (step (a, c), step (b, c));
}

namespace
{
  using CloudI = pcl::PointCloud<pcl::PointXYZI>;
  using FilterI = arcfilter::RangeAwareTemporalFilter<pcl::PointXYZI>;

  pcl::PointXYZI
  polarI (double r, double az_deg, float intensity)
  {
    pcl::PointXYZI p;
    p.x = float (r * std::cos (az_deg * kDeg));
    p.y = float (r * std::sin (az_deg * kDeg));
    p.z = 0.f;
    p.intensity = intensity;
    return p;
  }

  // Point 0 at 10 m, azimuth 0, with \a intensity; then ring neighbours (weak unless told) at
  // the given azimuths, 0.035 m per 0.2 deg, all within R(10 m) = 0.105 m of point 0.
  CloudI
  returnWithNeighbours (float intensity, std::initializer_list<double> az, float neighbour_intensity = 0.f)
  {
    CloudI c;
    c.push_back (polarI (10.0, 0.0, intensity));
    for (const double a : az)
      c.push_back (polarI (10.0, a, neighbour_intensity));
    return c;
  }

}

TEST (RangeAwareTemporalFilter, R7WeakReturnWithOneNeighbourIsRemovedAStrongOneKept)
{
  // Two weak returns (intensity 0, below I_weak = 1) side by side, as two snowflakes: one
  // neighbour satisfies R1 (K = 1) but not R7 (K_w = 3), both removed. With point 0 strong
  // (intensity 1, at the threshold) it is kept by R1, and the weak one beside it too: it has a
  // full-strength neighbour (the edge of a surface).
  FilterI f;
  EXPECT_TRUE (f.getWeakReturns ());
  const auto weak = returnWithNeighbours (0.f, {0.2});
  EXPECT_TRUE (step (f, weak).empty ());
  EXPECT_EQ (f.getLastReasons ()[0], FilterI::Weak);
  EXPECT_EQ (f.getLastReasons ()[1], FilterI::Weak);
  FilterI g;
  EXPECT_EQ (step (g, returnWithNeighbours (1.f, {0.2})), (pcl::Indices{0, 1}));
  EXPECT_EQ (g.getLastReasons ()[0], FilterI::Supported);
  EXPECT_EQ (g.getLastReasons ()[1], FilterI::Supported);
}

TEST (RangeAwareTemporalFilter, R7WeakReturnBesideAFullStrengthReturnIsKept)
{
  // A weak return with one strong neighbour (a mixed pixel on a surface's edge) is kept; with a
  // weak neighbour it is not. Beside a strong return it still needs R1's K: with K = 2 one
  // strong neighbour is not enough.
  FilterI f;
  EXPECT_EQ (step (f, returnWithNeighbours (0.f, {0.2}, 20.f)), (pcl::Indices{0, 1}));
  EXPECT_EQ (f.getLastReasons ()[0], FilterI::Supported);
  FilterI g;
  EXPECT_FALSE (has (step (g, returnWithNeighbours (0.f, {0.2}, 0.5f)), 0));
  FilterI h;
  h.setSupport (true, 3.0, 0.1, 2);
  EXPECT_FALSE (has (step (h, returnWithNeighbours (0.f, {0.2}, 20.f)), 0));
  EXPECT_TRUE (has (step (h, returnWithNeighbours (0.f, {-0.2, 0.2}, 20.f)), 0));
}

TEST (RangeAwareTemporalFilter, R7WeakReturnNeedsKwNeighbours)
{
  // Two neighbours are not enough for a weak return, three are.
  FilterI f;
  EXPECT_FALSE (has (step (f, returnWithNeighbours (0.f, {-0.2, 0.2})), 0));
  FilterI g;
  EXPECT_TRUE (has (step (g, returnWithNeighbours (0.f, {-0.2, 0.2, 0.4})), 0));
  EXPECT_EQ (g.getLastReasons ()[0], FilterI::Supported);
  // K_w is the least support: with K_w = 4 three neighbours do not suffice.
  FilterI h;
  h.setWeakReturns (true, 1.f, 4);
  EXPECT_FALSE (has (step (h, returnWithNeighbours (0.f, {-0.2, 0.2, 0.4})), 0));
}

TEST (RangeAwareTemporalFilter, R7NearTheSensorAWeakReturnNeedsWhatAScanLineEndHas)
{
  // At 5 m R = R_min = 0.1 m holds floor(0.1 / (5 m * 0.2 deg)) = 5 returns of a ring on one
  // side; at 10 m and beyond R = 3 rho dA holds 3.
  FilterI f;
  EXPECT_EQ (f.weakSupport (5.0), 5);
  EXPECT_EQ (f.weakSupport (10.0), 3);
  EXPECT_EQ (f.weakSupport (30.0), 3);
  // A weak return at 5 m on the end of a line of 4 returns (0.0175 m apart) is removed, on the
  // end of a line of 5 kept.
  CloudI c;
  c.push_back (polarI (5.0, 0.0, 0.f));
  for (int i = 1; i <= 4; ++i)
    c.push_back (polarI (5.0, 0.2 * i, 0.f));
  FilterI g;
  EXPECT_FALSE (has (step (g, c), 0));
  c.push_back (polarI (5.0, 1.0, 0.f));
  FilterI h;
  EXPECT_TRUE (has (step (h, c), 0));
}

TEST (RangeAwareTemporalFilter, R7OffOrNoIntensityKeepsTheWeakReturn)
{
  const auto weak = returnWithNeighbours (0.f, {0.2});
  // The ablation switch.
  FilterI f;
  f.setWeakReturns (false);
  EXPECT_EQ (step (f, weak), (pcl::Indices{0, 1}));
  EXPECT_EQ (f.getLastReasons ()[0], FilterI::Supported);
  // An input whose intensity field is not a measurement (a file without one reads 0).
  FilterI g;
  g.setIntensityValid (false);
  EXPECT_EQ (step (g, weak), (pcl::Indices{0, 1}));
  // A point type without intensity: the same geometry, both kept by R1.
  Cloud c;
  for (const auto &p : weak)
    c.push_back (pcl::PointXYZ (p.x, p.y, p.z));
  Filter x;
  EXPECT_EQ (step (x, c), (pcl::Indices{0, 1}));
  EXPECT_EQ (x.getLastReasons ()[0], Filter::Supported);
}

TEST (RangeAwareTemporalFilter, R7BeyondReachAndConfirmedStructureStillKeepWeakReturns)
{
  // R7 only raises the support a return needs: a weak pair beyond the 40 m reach is kept by R5,
  // and a weak pair seen P = 5 scans apart confirms its voxel (R3) and is kept from then on (R2).
  FilterI f;
  CloudI far;
  far.push_back (polarI (60.0, 0.0, 0.f));
  far.push_back (polarI (60.0, 0.2, 0.f));
  EXPECT_EQ (step (f, far), (pcl::Indices{0, 1}));
  EXPECT_EQ (f.getLastReasons ()[0], FilterI::BeyondReach);

  FilterI g;
  const auto pair = returnWithNeighbours (0.f, {0.2});
  EXPECT_TRUE (step (g, pair).empty ());  // scan 0: both weak returns removed
  const CloudI empty_scan;
  for (int s = 1; s < 5; ++s)
    step (g, empty_scan);
  EXPECT_EQ (step (g, pair), (pcl::Indices{0, 1}));  // scan 5: confirmed
  EXPECT_EQ (g.getLastReasons ()[0], FilterI::Confirmed);
  EXPECT_EQ (step (g, pair), (pcl::Indices{0, 1}));  // scan 6: persistent
  EXPECT_EQ (g.getLastReasons ()[0], FilterI::Persistent);
}

TEST (RangeAwareTemporalFilter, R7RawIntensityThresholdFallsAsOneOverRangeSquared)
{
  FilterI f;
  EXPECT_DOUBLE_EQ (f.weakThreshold (5.0), 1.0);   // range-compensated: the same at every range
  EXPECT_DOUBLE_EQ (f.weakThreshold (50.0), 1.0);
  f.setWeakReturns (true, 8.f, 3, 10.0);
  EXPECT_DOUBLE_EQ (f.weakThreshold (10.0), 8.0);
  EXPECT_DOUBLE_EQ (f.weakThreshold (20.0), 2.0);
  // Intensity 3 at 10 m is weak (threshold 8), so one weak neighbour is not enough; at 20 m
  // (threshold 2) it is not weak.
  EXPECT_FALSE (has (step (f, returnWithNeighbours (3.f, {0.2})), 0));
  CloudI far;
  far.push_back (polarI (20.0, 0.0, 3.f));
  far.push_back (polarI (20.0, 0.2, 0.f));
  EXPECT_TRUE (has (step (f, far), 0));
}

TEST (RangeAwareTemporalFilter, PreparedAheadOnAnotherThreadGivesTheSameDecisions)
{
  // A wall that drifts, lone returns (arcs) that move, a NaN and a far return, over 8 scans.
  std::vector<Cloud::Ptr> scans;
  for (int s = 0; s < 8; ++s)
  {
    Cloud::Ptr c (new Cloud);
    wall (*c, 15.0 + 0.05 * s, 0.0, 20.0);
    for (int k = 0; k < 6; ++k)
      c->push_back (polar (6.0 + 3.0 * k + 0.3 * s, 40.0 + 25.0 * k + 7.0 * s, 1.0 + 0.2 * k));
    c->push_back (pcl::PointXYZ (std::numeric_limits<float>::quiet_NaN (), 0.f, 0.f));
    c->push_back (polar (55.0, 200.0));
    scans.push_back (c);
  }
  auto run = [&] (Filter &f, int mode) {
    // mode 0: plain; 1: prepared on another thread; 2: prepared for the previous cloud (ignored);
    // 3: prepared, then every voxel key made one (the prepared data must be what decides).
    std::vector<pcl::Indices> out;
    for (std::size_t s = 0; s < scans.size (); ++s)
    {
      if (mode > 0)
      {
        auto p = std::make_shared<Filter::Prepared> ();
        const Cloud &target = (mode == 2 && s > 0) ? *scans[s - 1] : *scans[s];
        std::thread t ([&] { f.prepare (target, *p); });
        t.join ();
        if (mode == 3)
          std::fill (p->keys.begin (), p->keys.end (), p->keys.front ());
        f.setPrepared (p);
      }
      f.setInputCloud (scans[s]);
      pcl::Indices kept;
      f.filter (kept);
      out.push_back (kept);
    }
    return out;
  };
  Filter plain, ahead, stale, tampered;
  const auto want = run (plain, 0);
  EXPECT_EQ (run (ahead, 1), want);
  EXPECT_EQ (run (stale, 2), want);
  EXPECT_NE (run (tampered, 3), want);
  EXPECT_EQ (ahead.getLastReasons (), plain.getLastReasons ());
  // The arcs are removed and the wall kept in the last scan, so the comparison is not vacuous.
  EXPECT_TRUE (has (want.back (), 0));
  EXPECT_FALSE (has (want.back (), int (scans.back ()->size ()) - 4));
}

namespace
{
  // A return at range r, azimuth and elevation in degrees (sensor at the origin, rings about z).
  template <typename PointT> PointT
  spherical (double r, double az_deg, double el_deg)
  {
    PointT p;
    p.x = float (r * std::cos (el_deg * kDeg) * std::cos (az_deg * kDeg));
    p.y = float (r * std::cos (el_deg * kDeg) * std::sin (az_deg * kDeg));
    p.z = float (r * std::sin (el_deg * kDeg));
    return p;
  }
}

TEST (RangeAwareTemporalFilter, R8APoleHitOncePerRingIsSupportedAcrossRings)
{
  // A vertical pole at 20 m, thinner than one azimuth step: one return on each of four rings
  // (VLP-16, 2 deg apart, same azimuth), 0.70 m from the next, beyond R(20 m) = 0.21 m but within
  // kappa rho dE = 2.09 m. R1 alone removes all four; R8 keeps them.
  Cloud pole;
  for (double el : {-3.0, -1.0, 1.0, 3.0})
    pole.push_back (spherical<pcl::PointXYZ> (20.0, 30.0, el));
  Filter f;
  EXPECT_TRUE (f.getRingSupport ());
  EXPECT_EQ (step (f, pole), (pcl::Indices{0, 1, 2, 3}));
  for (int i = 0; i < 4; ++i)
    EXPECT_EQ (f.getLastReasons ()[i], Filter::AcrossRings) << i;
  Filter g;
  g.setRingSupport (false);
  EXPECT_TRUE (step (g, pole).empty ());
  Filter h;
  h.setSupport (false);  // R8 is part of in-scan support
  EXPECT_TRUE (step (h, pole).empty ());
  Filter::Sensor ringless;
  ringless.rings = false;  // no rings to be across: R8 does not act
  Filter r;
  r.setSensor (ringless);
  EXPECT_TRUE (r.getRingSupport ());
  EXPECT_TRUE (step (r, pole).empty ());
}

TEST (RangeAwareTemporalFilter, R8TakesTheRingGapAtTheReturnsElevation)
{
  // A pole at 20 m crossing two sparse rings 4 deg apart (9 and 13 deg: 1.40 m, within kappa rho
  // 4 deg = 4.19 m), and two dense ones 0.5 deg apart at the horizon with every return between
  // them missing but one 1.5 deg off (no ring at 1.5 deg): ring spacing 1 deg everywhere.
  Cloud c;
  c.push_back (spherical<pcl::PointXYZ> (20.0, 30.0, 9.0));
  c.push_back (spherical<pcl::PointXYZ> (20.0, 30.0, 13.0));
  c.push_back (spherical<pcl::PointXYZ> (20.0, 80.0, 0.0));
  c.push_back (spherical<pcl::PointXYZ> (20.0, 80.0, 2.0));
  Filter::Sensor s;
  s.elevation_step = 1.0 * kDeg;
  Filter plain;
  plain.setSensor (s);
  EXPECT_TRUE (step (plain, c).empty ());  // 4 and 2 deg apart: beyond 1.5 dE
  // The table: 4 deg about 9-13 deg, 0.5 deg at the horizon. The sparse rings' returns are kept;
  // at the horizon the window stays at dE (the table only widens it), so 2 deg is still too far.
  s.ring_gaps = {{-1.0 * kDeg, 0.5 * kDeg}, {1.0 * kDeg, 0.5 * kDeg}, {9.0 * kDeg, 4.0 * kDeg}, {13.0 * kDeg, 4.0 * kDeg}};
  Filter table;
  table.setSensor (s);
  EXPECT_EQ (step (table, c), (pcl::Indices{0, 1}));
  EXPECT_EQ (table.getLastReasons ()[0], Filter::AcrossRings);
  EXPECT_EQ (table.getLastReasons ()[1], Filter::AcrossRings);
}

TEST (RangeAwareTemporalFilter, R8NeedsTheNeighbouringBeamNotJustANearbyReturn)
{
  // Pairs of lone returns, each pair 0.7-1.4 m apart (nearer than an arc particle's ~3 m), far
  // from the other pairs. Each pair breaks one bound of R8's window and is removed; the control
  // pair, inside every bound, is kept.
  Cloud c;
  // 0, 1: adjacent ring but 0.8 deg apart in azimuth (> kappa dA = 0.6 deg).
  c.push_back (spherical<pcl::PointXYZ> (20.0, 100.0, 0.0));
  c.push_back (spherical<pcl::PointXYZ> (20.0, 100.8, 2.0));
  // 2, 3: the same azimuth but two rings apart (4 deg > 1.5 dE), 1.4 m < kappa rho dE.
  c.push_back (spherical<pcl::PointXYZ> (20.0, 150.0, 0.0));
  c.push_back (spherical<pcl::PointXYZ> (20.0, 150.0, 4.0));
  // 4, 5: the adjacent ring's beam, but 1.2 m deeper: 1.25 m apart, beyond kappa rho dE
  // (1.05 m at 10 m, 1.17 m at 11.2 m).
  c.push_back (spherical<pcl::PointXYZ> (10.0, 200.0, 0.0));
  c.push_back (spherical<pcl::PointXYZ> (11.2, 200.0, 2.0));
  // 6, 7: control: the adjacent ring's beam 0.9 m deeper, 0.97 m apart: kept.
  c.push_back (spherical<pcl::PointXYZ> (10.0, 250.0, 0.0));
  c.push_back (spherical<pcl::PointXYZ> (10.9, 250.3, 2.0));
  // 8, 9: the same ring, 0.4 deg apart in azimuth, 1.0 m deeper: within kappa rho dE (1.05 m at
  // 10 m) and the column, but a return of the point's own ring, beyond R(rho) = 0.10 m and R9's
  // reach kappa rho G dA = 0.84 m: removed.
  c.push_back (spherical<pcl::PointXYZ> (10.0, 300.0, 0.0));
  c.push_back (spherical<pcl::PointXYZ> (11.0, 300.4, 0.0));
  Filter f;
  EXPECT_EQ (step (f, c), (pcl::Indices{6, 7}));
  for (int i : {0, 1, 2, 3, 4, 5, 8, 9})
    EXPECT_EQ (f.getLastReasons ()[i], Filter::Unsupported) << i;
}

TEST (RangeAwareTemporalFilter, R8KeepsAWireCrossingTheRingsAtAShallowAngleNotAReturnBesideIt)
{
  // A straight wire 20 m out crossing the rings (VLP-16, 2 deg apart) at a shallow angle: each
  // crossing 1.2 m along the wire from the last and 2.5 deg aside in azimuth, beyond R8's column
  // (kappa dA = 0.6 deg) and R9's cone (G dA = 1.6 deg). R(20 m) = 0.21 m, so R1 supports none.
  auto along = [] (const pcl::PointXYZ &a, const pcl::PointXYZ &b, double t) {
    return pcl::PointXYZ (float (a.x + t * (b.x - a.x)), float (a.y + t * (b.y - a.y)), float (a.z + t * (b.z - a.z)));
  };
  auto wire = [] (double az) {
    return std::make_pair (spherical<pcl::PointXYZ> (20.0, az, -3.0), spherical<pcl::PointXYZ> (20.3, az + 2.5, -1.0));
  };
  Cloud c;
  // 0-3: four crossings of one wire: kept, the end ones by the crossings after them.
  auto [a0, b0] = wire (30.0);
  for (double t : {0.0, 1.0, 2.0, 3.0})
    c.push_back (along (a0, b0, t));
  // 4, 5: two crossings only: a line needs a third. Removed.
  auto [a1, b1] = wire (90.0);
  c.push_back (a1);
  c.push_back (b1);
  // 6-8: the middle return 0.6 m nearer the sensor than the wire's line (an arc particle beside a
  // conductor whose own crossing is missing); the tube is half R(rho), 0.10 m. Removed, and the
  // two crossings with it.
  auto [a2, b2] = wire (150.0);
  c.push_back (a2);
  c.push_back (spherical<pcl::PointXYZ> (20.3 - 0.6, 152.5, -1.0));
  c.push_back (along (a2, b2, 2.0));
  // 9-11: the middle return on the line but 0.7 of the way between the other two (spacings 1.6 and
  // 0.7 m, ratio 2.3): not a wire's even crossings. The middle one is removed; the outer ones,
  // two rings apart (4 deg), each see only it.
  auto [a3, b3] = wire (210.0);
  c.push_back (a3);
  c.push_back (along (a3, b3, 1.4));
  c.push_back (along (a3, b3, 2.0));
  Filter f;
  EXPECT_EQ (step (f, c), (pcl::Indices{0, 1, 2, 3}));
  for (int i = 0; i < 4; ++i)
    EXPECT_EQ (f.getLastReasons ()[i], Filter::AcrossRings) << i;
  for (int i = 4; i < 12; ++i)
    EXPECT_EQ (f.getLastReasons ()[i], Filter::Unsupported) << i;
  Filter g;
  g.setRingSupport (false);
  EXPECT_TRUE (step (g, c).empty ());
  // Rings 0.5 deg apart: crossings 0.30 m apart (0.7 deg aside), beyond R(rho) but within 2 R(rho),
  // where three returns of any rough surface line up within half R by chance. With R9 off (its
  // cone would bridge them), removed.
  Cloud dense;
  for (int k = -1; k <= 1; ++k)
    dense.push_back (spherical<pcl::PointXYZ> (20.0, 30.0 + 0.7 * k, 0.5 * k));
  Filter::Sensor s;
  s.elevation_step = 0.5 * kDeg;
  Filter h;
  h.setSensor (s);
  h.setGapSupport (false);
  EXPECT_TRUE (step (h, dense).empty ());
}

TEST (RangeAwareTemporalFilter, R8DoesNotSupportAWeakReturn)
{
  // The pole of R8's first case, with weak returns (intensity 0): R7 asks for a surface's support
  // within R(rho), which a neighbouring beam's return is not. With full-strength returns (20)
  // the pole is kept.
  CloudI pole;
  for (double el : {-1.0, 1.0})
  {
    auto p = spherical<pcl::PointXYZI> (20.0, 30.0, el);
    p.intensity = 0.f;
    pole.push_back (p);
  }
  FilterI f;
  EXPECT_TRUE (step (f, pole).empty ());
  for (auto &p : pole)
    p.intensity = 20.f;
  FilterI g;
  EXPECT_EQ (step (g, pole), (pcl::Indices{0, 1}));
}

TEST (RangeAwareTemporalFilter, R9BridgesADropoutOnTheSameSurfaceOnly)
{
  // Lone returns on one ring (elevation 0, VLP-16: dA 0.2 deg, G = 8 steps = 1.6 deg), each pair
  // far from the others. R(20 m) = 0.21 m, so R1 supports none of them; the rings hold nothing
  // else, so R8 cannot either.
  Cloud c;
  // 0, 1: a wall at 20 m with the four returns between them missing: 1.0 deg apart, 0.35 m
  // (within kappa rho phi = 1.05 m): both kept, AcrossGap.
  c.push_back (spherical<pcl::PointXYZ> (20.0, 10.0, 0.0));
  c.push_back (spherical<pcl::PointXYZ> (20.0, 11.0, 0.0));
  // 2, 3: 2.0 deg apart (10 steps > G), 0.70 m: removed.
  c.push_back (spherical<pcl::PointXYZ> (20.0, 60.0, 0.0));
  c.push_back (spherical<pcl::PointXYZ> (20.0, 62.0, 0.0));
  // 4: a particle in front of a surface 1.5 m deeper, whose returns 5, 6 lie 1.0 deg to either
  // side (1.54 m > kappa rho phi = 1.05 m, within the reach kappa rho G dA = 1.68 m): removed. The
  // surface's returns, 10 steps apart, have the particle nearer beside them, as an edge-on surface
  // would give, and are kept.
  c.push_back (spherical<pcl::PointXYZ> (20.0, 110.0, 0.0));
  c.push_back (spherical<pcl::PointXYZ> (21.5, 109.0, 0.0));
  c.push_back (spherical<pcl::PointXYZ> (21.5, 111.0, 0.0));
  Filter f;
  EXPECT_TRUE (f.getGapSupport ());
  EXPECT_EQ (step (f, c), (pcl::Indices{0, 1, 5, 6}));
  for (int i : {0, 1, 5, 6})
    EXPECT_EQ (f.getLastReasons ()[i], Filter::AcrossGap) << i;
  for (int i = 2; i < 5; ++i)
    EXPECT_EQ (f.getLastReasons ()[i], Filter::Unsupported) << i;
  Filter g;
  g.setGapSupport (false);
  EXPECT_TRUE (step (g, c).empty ());
  Filter h;
  h.setGapSupport (true, 12.0);  // a longer dropout bridged: pair 2, 3 too
  EXPECT_EQ (step (h, c), (pcl::Indices{0, 1, 2, 3, 5, 6}));
  Filter s;
  s.setSupport (false);  // R9 is part of in-scan support
  EXPECT_TRUE (step (s, c).empty ());
}

TEST (RangeAwareTemporalFilter, R9KeepsASurfaceSeenEdgeOnAlongItsRing)
{
  // A VLP-16 (dA 0.2 deg, dE 2 deg, G = 8 steps: a cone of 1.6 deg, and a reach kappa rho G dA of
  // 1.68 m at 20 m). Each pair lies far from the others; R(20 m) = 0.21 m supports none of them.
  Cloud c;
  // 0, 1: a wall seen edge-on along one ring, 1 deg apart (beyond R8's column of kappa dA =
  // 0.6 deg) and 1.5 m deeper (incidence 77 deg): 1.54 m apart, beyond kappa rho phi = 1.05 m,
  // within the reach. Both kept: the surface ends at each of them.
  c.push_back (spherical<pcl::PointXYZ> (20.0, 10.0, 0.0));
  c.push_back (spherical<pcl::PointXYZ> (21.5, 11.0, 0.0));
  // 2, 3, 4: a surface through the middle return, 1.4 m nearer and deeper 1 deg to either side
  // (1.44 m apart): nearer on one side, deeper on the other. All kept.
  c.push_back (spherical<pcl::PointXYZ> (18.6, 59.0, 0.0));
  c.push_back (spherical<pcl::PointXYZ> (20.0, 60.0, 0.0));
  c.push_back (spherical<pcl::PointXYZ> (21.4, 61.0, 0.0));
  // 5, 6: 1.2 m deeper but 1.8 deg apart, outside the cone: removed.
  c.push_back (spherical<pcl::PointXYZ> (20.0, 110.0, 0.0));
  c.push_back (spherical<pcl::PointXYZ> (21.2, 111.8, 0.0));
  Filter f;
  EXPECT_EQ (step (f, c), (pcl::Indices{0, 1, 2, 3, 4}));
  EXPECT_EQ (f.getLastReasons ()[0], Filter::AcrossGap);
  EXPECT_EQ (f.getLastReasons ()[1], Filter::AcrossGap);
  EXPECT_EQ (f.getLastReasons ()[3], Filter::AcrossGap);
  // Across rings only within R8's window, 1.5 dE: with rings 0.4 deg apart (window 0.6 deg), a
  // return 1.6 m deeper one ring up is a surface edge-on (1.61 m away: beyond R8's kappa rho dE,
  // 0.42 m); three rings up (1.2 deg, 1.66 m away) it is not, though it lies in the cone and
  // within the reach.
  Cloud d;
  d.push_back (spherical<pcl::PointXYZ> (20.0, 10.0, 0.0));
  d.push_back (spherical<pcl::PointXYZ> (21.6, 10.2, 0.4));
  d.push_back (spherical<pcl::PointXYZ> (20.0, 60.0, 0.0));
  d.push_back (spherical<pcl::PointXYZ> (21.6, 60.2, 1.2));
  Filter::Sensor dense;
  dense.elevation_step = 0.4 * kDeg;
  Filter g;
  g.setSensor (dense);
  EXPECT_EQ (step (g, d), (pcl::Indices{0, 1}));
  // A wire is not a surface: a particle behind a wire confirmed over 6 scans (voxel (20, 0, 3))
  // is removed; beside a plane in the wire's
  // place, or while the wire's voxel is unconfirmed, it is kept as an edge-on surface.
  Cloud wire, patch;
  for (int i = 0; i < 5; ++i)
    wire.push_back (pcl::PointXYZ (20.f, 0.1f + 0.2f * i, 3.f));
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      patch.push_back (pcl::PointXYZ (19.6f + 0.2f * i, 0.1f + 0.2f * j, 3.f));
  // 22 m out, 1.76 m deeper than the wire's returns, 0.7-1.3 deg beside the two nearest in angle
  // (1.78 and 1.83 m away: beyond kappa rho phi, 0.82 and 1.48 m; within the reach, 1.84 m).
  const auto particle = spherical<pcl::PointXYZ> (22.0, 3.3, 8.5);
  auto probe = [&] (const Cloud &structure, int scans) {
    Filter w;
    for (int s = 0; s < scans; ++s)
      step (w, structure);
    Cloud e = structure;
    e.push_back (particle);
    step (w, e);
    return w.getLastReasons ()[structure.size ()];
  };
  EXPECT_EQ (probe (wire, 6), Filter::Unsupported);
  EXPECT_TRUE (Filter::keeps (probe (patch, 6)));
  EXPECT_EQ (probe (wire, 0), Filter::AcrossGap);
}

TEST (RangeAwareTemporalFilter, R9WithoutRingsTakesSupportFromBehindOnlyFromASurfaceFacingTheSensor)
{
  // A pattern without rings, 0.6 deg between neighbouring returns: G = 8 gives a cone of 4.8 deg.
  // Groups of returns 4 deg apart in azimuth (rho phi = 1.40 m at 20 m), far from each other; R1's
  // R(20 m) = 0.63 m supports none of them, and a point needs a supporter no deeper than
  // 20 m + R / 2 = 20.31 m.
  Cloud c;
  // 0, 1: a particle at 20 m and the surface behind it at 23.5 m: 3.81 m apart, within kappa rho
  // phi = 4.19 m, but 3.5 m deeper (2.5 rho phi): the particle is removed without rings; the
  // surface has the particle in front of it and is kept.
  c.push_back (spherical<pcl::PointXYZ> (20.0, 10.0, 0.0));
  c.push_back (spherical<pcl::PointXYZ> (23.5, 14.0, 0.0));
  // 2, 3, 4: a surface facing the sensor within 45 deg, 1 m deeper each 4 deg: 2 has 4 nearer on
  // one side and 3 deeper on the other, and is kept, as is 3. Its nearest end, 4, has the surface
  // only behind it, as a particle in front of it would: removed.
  c.push_back (spherical<pcl::PointXYZ> (20.0, 60.0, 0.0));
  c.push_back (spherical<pcl::PointXYZ> (21.0, 64.0, 0.0));
  c.push_back (spherical<pcl::PointXYZ> (19.0, 56.0, 0.0));
  // 5, 6, 7: a particle 1.2 m in front of a surface that faces the sensor, whose returns lie 4 deg
  // to either side (1.84 m away, 1.2 m <= rho phi deeper): removed; the surface's returns, 8 deg
  // apart, have only the particle in their cones, nearer: kept.
  c.push_back (spherical<pcl::PointXYZ> (20.0, 110.0, 0.0));
  c.push_back (spherical<pcl::PointXYZ> (21.2, 106.0, 0.0));
  c.push_back (spherical<pcl::PointXYZ> (21.2, 114.0, 0.0));
  Filter::Sensor ringless;
  ringless.azimuth_step = 0.6 * M_PI / 180.0;
  ringless.rings = false;
  Filter f;
  f.setSensor (ringless);
  EXPECT_EQ (step (f, c), (pcl::Indices{1, 2, 3, 6, 7}));
  for (int i : {0, 4, 5})
    EXPECT_EQ (f.getLastReasons ()[i], Filter::Unsupported) << i;
  for (int i : {1, 2, 3, 6, 7})
    EXPECT_EQ (f.getLastReasons ()[i], Filter::AcrossGap) << i;
  // Along a ring the cone holds a few returns of the ring, and R9 takes R1's bound either way.
  Filter::Sensor ring = ringless;
  ring.rings = true;
  Filter g;
  g.setSensor (ring);
  EXPECT_EQ (step (g, c), (pcl::Indices{0, 1, 2, 3, 4, 5, 6, 7}));
}

TEST (RangeAwareTemporalFilter, R9WithoutRingsTakesNoSupportFromTheSurfaceAParticleFloatsInFrontOf)
{
  // A pattern without rings, 0.6 deg between neighbouring returns (G = 8: a cone of 4.8 deg), over
  // flat ground 10 m below the sensor: a 5 x 5 grid of ground returns 3 deg apart about azimuth 0,
  // elevation -30 deg (0.9-1.1 m apart, beyond R1's R(rho) = 0.63 m at 20 m). Between the rays of
  // the grid, at azimuth 1.5 deg and elevation -28.5 deg (ground 20.9 m out):
  //   P a particle 1.6 m nearer than the ground, 0.76 m above it. The steeper rays of the disc end
  //     nearer than P, within R9's bound of it, so the disc alone supports it; but it floats in
  //     front of the plane of its supporters, 0.76 m off against their millimetres: removed;
  //   G a ground return in the same place: on that plane, kept by R9.
  const double h = 10.0;
  auto ground = [&] (double az, double el) { return spherical<pcl::PointXYZ> (h / std::sin (-el * kDeg), az, el); };
  Cloud grid;
  for (int i = -2; i <= 2; ++i)
    for (int j = -2; j <= 2; ++j)
      grid.push_back (ground (3.0 * i, -30.0 + 3.0 * j));
  const double az = 1.5, el = -28.5, rho = h / std::sin (-el * kDeg);
  Filter::Sensor ringless;
  ringless.azimuth_step = 0.6 * M_PI / 180.0;
  ringless.rings = false;
  auto probe = [&] (const pcl::PointXYZ &q) {
    Filter f;
    f.setSensor (ringless);
    Cloud c = grid;
    c.push_back (q);
    step (f, c);
    for (std::size_t i = 0; i < grid.size (); ++i)
      EXPECT_TRUE (Filter::keeps (f.getLastReasons ()[i])) << i;
    return f.getLastReasons ().back ();
  };
  EXPECT_EQ (probe (spherical<pcl::PointXYZ> (rho - 1.6, az, el)), Filter::Unsupported);
  EXPECT_EQ (probe (ground (az, el)), Filter::AcrossGap);
}

TEST (RangeAwareTemporalFilter, R9TakesNoSupportFromAWireForAPointOffIt)
{
  // A pattern without rings, 0.6 deg between neighbouring returns (G = 8: a cone of 4.8 deg), and a
  // wire along y at x = 20 m, z = 3 m, confirmed in voxel (20, 0, 3) over scans 0-5 (five returns
  // 0.2 m apart). In scan 6, beside the wire's returns:
  //   P a particle below and behind it, (21.5, 0.5, 2): 1.80 m from the nearest wire return, whose
  //     ray is 3.2 deg from its own (kappa rho phi = 3.6 m at 21.6 m) and 1.4 m nearer the sensor:
  //     R9's bound holds, but a wire is not a surface reaching the particle: removed;
  //   A a return on the wire's line 1.6 m past its last return, (20, 2.5, 3): kept by R9.
  // R(rho) = 0.68 m and R6's 1 m keep neither. A rough patch in the wire's place (4 x 4, z = 3
  // +- 0.3 m, as foliage) is a surface and still supports P, which lies within C sigma of its mean
  // plane; so does the wire while its voxel is unconfirmed. With rings (2 deg apart, the same 0.6
  // deg along them) the wire supports P no more.
  Cloud wire, patch;
  for (int i = 0; i < 5; ++i)
    wire.push_back (pcl::PointXYZ (20.f, 0.1f + 0.2f * i, 3.f));
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      patch.push_back (pcl::PointXYZ (19.6f + 0.2f * i, 0.1f + 0.2f * j, (i + j) % 2 ? 3.3f : 2.7f));
  const pcl::PointXYZ particle (21.5f, 0.5f, 2.f), along (20.f, 2.5f, 3.f);
  Filter::Sensor ringless;
  ringless.azimuth_step = 0.6 * M_PI / 180.0;
  ringless.rings = false;
  // Feeds `structure` for `scans` scans, then the structure with the two probes; gives the probes'
  // reasons.
  auto run = [&] (const Cloud &structure, int scans, bool rings) {
    Filter f;
    Filter::Sensor sensor = ringless;
    sensor.rings = rings;
    f.setSensor (sensor);
    for (int s = 0; s < scans; ++s)
      step (f, structure);
    Cloud c = structure;
    c.push_back (particle);
    c.push_back (along);
    step (f, c);
    const auto &r = f.getLastReasons ();
    return std::make_pair (r[structure.size ()], r[structure.size () + 1]);
  };
  const auto wired = run (wire, 6, false);
  EXPECT_EQ (wired.first, Filter::Unsupported);
  EXPECT_EQ (wired.second, Filter::AcrossGap);
  EXPECT_EQ (run (patch, 6, false).first, Filter::AcrossGap);
  EXPECT_EQ (run (wire, 0, false).first, Filter::AcrossGap);
  EXPECT_EQ (run (wire, 6, true).first, Filter::Unsupported);
  EXPECT_EQ (run (wire, 0, true).first, Filter::AcrossGap);
}

TEST (RangeAwareTemporalFilter, R9TakesNoSupportFromAWireCrossingSeenInTheScanForAPointOffIt)
{
  // VLP-16 rings (2 deg apart, dA 0.2 deg) at 26 m: R(rho) = 0.27 m, R9's cone G dA = 1.6 deg.
  //   0-2 a pole crossing the rings at elevation -2, 0 and 2 deg, azimuth 30 (and -4: 12): each
  //       crossing one firing wide, 0.91 m from the next, on one line: a wire's (R8 keeps them);
  //   3   a particle on the middle ring 1.4 deg (7 steps, 0.64 m) aside, within R9's bound
  //       kappa rho phi = 1.9 m of the pole's crossing of its ring, which supports only a point
  //       on the pole's line: removed;
  //   4   a return on the pole's line between the crossings (elevation -0.9, 0.41 m from the
  //       middle one, 1.66 deg from the particle): with R8 off, R9 keeps it from the crossings
  //       beside it, which support a point on their line.
  // 5-10 the same pole at azimuth 90 with its middle crossing 4 firings wide (a surface along the
  // ring, azimuth 89.4-90): that crossing is no wire, and the particle beside it (11) is bridged.
  Cloud c;
  for (double el : {-2.0, 0.0, 2.0})
    c.push_back (spherical<pcl::PointXYZ> (26.0, 30.0, el));
  c.push_back (spherical<pcl::PointXYZ> (26.0, 31.4, 0.0));
  c.push_back (spherical<pcl::PointXYZ> (26.0, 30.0, -0.9));
  for (double el : {-2.0, 2.0})
    c.push_back (spherical<pcl::PointXYZ> (26.0, 90.0, el));
  for (double az : {89.4, 89.6, 89.8, 90.0})
    c.push_back (spherical<pcl::PointXYZ> (26.0, az, 0.0));
  c.push_back (spherical<pcl::PointXYZ> (26.0, 91.4, 0.0));
  c.push_back (spherical<pcl::PointXYZ> (26.0, 30.0, -4.0));
  Filter f;
  const pcl::Indices kept = step (f, c);
  EXPECT_EQ (f.getLastReasons ()[3], Filter::Unsupported);
  EXPECT_EQ (f.getLastReasons ()[11], Filter::AcrossGap);
  for (int i : {0, 1, 2, 4, 12})
    EXPECT_TRUE (has (kept, i)) << i;
  Filter g;
  g.setRingSupport (false);
  step (g, c);
  EXPECT_EQ (g.getLastReasons ()[3], Filter::Unsupported);
  EXPECT_EQ (g.getLastReasons ()[4], Filter::AcrossGap);
  EXPECT_EQ (g.getLastReasons ()[11], Filter::AcrossGap);
}

TEST (RangeAwareTemporalFilter, R12KeepsAReturnSeenThroughAnOpeningOfConfirmedStructureNotOneInFreeAir)
{
  // VLP-16 rings (2 deg apart, dA 0.2 deg): a wall 10 m out on the rings at -2, 0 and 2 deg,
  // azimuth 0-20, seen for 5 scans, so that R3 confirms it in the sixth. In that scan its middle
  // ring misses some firings, and lone returns lie 3.6 deg or more apart (beyond R9's cone):
  //   A az 2: 14 m, behind the wall, whose firings above and below at az 2 ended on it: kept;
  //   F az 8: 7 m, in front of the wall: removed;
  //   O az 14: 14 m, behind the wall where the ring below missed too: removed;
  //   E az 20.4: 14 m, two steps past the wall's end, so the firings above and below at its
  //     azimuth found nothing (R8's column, 0.6 deg, would reach the wall's last ones): removed;
  //   S az 30: 14 m, no wall: removed.
  auto wallScan = [] (bool last) {
    Cloud c;
    for (double el : {-2.0, 0.0, 2.0})
      for (int k = 0; k <= 100; ++k)
      {
        const double az = 0.2 * k;
        const bool gap = last && el == 0.0 && (k == 10 || k == 40 || k == 70);
        if (!gap && !(last && el == -2.0 && k == 70))
          c.push_back (spherical<pcl::PointXYZ> (10.0, az, el));
      }
    return c;
  };
  Cloud last = wallScan (true);
  const int A = int (last.size ());
  last.push_back (spherical<pcl::PointXYZ> (14.0, 2.0, 0.0));
  last.push_back (spherical<pcl::PointXYZ> (7.0, 8.0, 0.0));
  last.push_back (spherical<pcl::PointXYZ> (14.0, 14.0, 0.0));
  last.push_back (spherical<pcl::PointXYZ> (14.0, 20.4, 0.0));
  last.push_back (spherical<pcl::PointXYZ> (14.0, 30.0, 0.0));
  for (bool on : {true, false})
  {
    Filter f;
    f.setShadowSupport (on);
    EXPECT_TRUE (f.getShadowSupport () == on);
    for (int s = 0; s < 5; ++s)
      step (f, wallScan (false));
    const auto kept = step (f, last);
    EXPECT_EQ (f.getLastReasons ()[0], Filter::Confirmed);
    EXPECT_EQ (f.getLastReasons ()[A], on ? Filter::Shadowed : Filter::Unsupported);
    EXPECT_EQ (has (kept, A), on);
    for (int i = A + 1; i < A + 5; ++i)
    {
      EXPECT_EQ (f.getLastReasons ()[i], Filter::Unsupported) << i - A;
      EXPECT_FALSE (has (kept, i)) << i - A;
    }
  }
  // The same wall seen once is not yet structure older than an arc: no shadow.
  Filter g;
  step (g, last);
  EXPECT_EQ (g.getLastReasons ()[0], Filter::Supported);
  EXPECT_EQ (g.getLastReasons ()[A], Filter::Unsupported);
  // Nor does a ring-less pattern have firings above and below.
  Filter h;
  Filter::Sensor ringless = h.getSensor ();
  ringless.rings = false;
  h.setSensor (ringless);
  for (int s = 0; s < 5; ++s)
    step (h, wallScan (false));
  step (h, last);
  EXPECT_NE (h.getLastReasons ()[A], Filter::Shadowed);
}

TEST (RangeAwareTemporalFilter, R12ShadowIndexFindsEveryReturnWithinHalfAStepOfAnAzimuth)
{
  // Returns on a spiral around the spin axis, every 0.07 deg; the index is asked for a few
  // azimuths (one at the 180 deg seam) and must visit every stored return within half an azimuth
  // step of each by atan2, for the VLP-16's step and for steps no sensor has (NaN, 0, 10 turns).
  for (const double step : {0.2 * kDeg, std::numeric_limits<double>::quiet_NaN (), 0.0, 20.0 * M_PI})
  {
    arcfilter::ratf::ShadowIndex index;
    index.begin (step);
    const std::vector<double> asked = {0.0, 37.3, 90.0, 179.95, -135.2};
    for (const double a : asked)
      index.want (Eigen::Vector3f (float (std::cos (a * kDeg)), float (std::sin (a * kDeg)), 0.f));
    std::vector<Eigen::Vector3f> all;
    for (int k = 0; k < 5143; ++k)
    {
      const double a = -180.0 + 0.07 * k, r = 5.0 + 0.01 * k;
      all.emplace_back (float (r * std::cos (a * kDeg)), float (r * std::sin (a * kDeg)), float (0.001 * k));
      index.add (all.back ().x (), all.back ().y (), [&] { return all.back ().z (); });
    }
    index.commit ();
    const double half = std::isfinite (step) && step > 0.0 && step < M_PI ? 0.5 * step : 0.0;
    for (const double a : asked)
    {
      const Eigen::Vector3d u (std::cos (a * kDeg), std::sin (a * kDeg), 0.0);
      std::vector<Eigen::Vector3f> seen;
      index.forEachAtAzimuth (u, [&] (const Eigen::Vector3f &v) { seen.push_back (v); return false; });
      int expected = 0;
      for (const auto &v : all)
      {
        const double d = std::remainder (std::atan2 (v.y (), v.x ()) - a * kDeg, 2.0 * M_PI);
        if (std::fabs (d) > half)
          continue;
        ++expected;
        EXPECT_TRUE (std::find (seen.begin (), seen.end (), v) != seen.end ()) << a << " " << step;
      }
      if (half > 0.0)
      {
        EXPECT_GE (expected, 1) << a;
      }
      EXPECT_LT (seen.size (), all.size () / 10 + 1 + (half > 0.0 ? 0 : all.size ())) << a << " " << step;
    }
  }
}

TEST (RangeAwareTemporalFilter, R10KeepsAReturnThatContinuesATrackOfLoneReturns)
{
  // Four lone returns per scan, 10-25 m away, far apart from each other, seen in scans 0, 1, 2:
  //   T a ring crossing a wire: 0.5 m further along it each scan (faster than 2 R(rho) = 0.42 m);
  //   J one particle seen three times, wandering 0.05 m;
  //   D a particle drifting 0.3 m per scan, slower than 2 R(rho) = 0.39 m there;
  //   O a track whose third return lies 0.5 m off where the first two point.
  // Only T's third return is kept (R10), and only with R10 on.
  auto scan = [] (int s) {
    Cloud c;
    c.push_back (pcl::PointXYZ (20.f, 0.5f * s, 3.f));                                   // T
    c.push_back (pcl::PointXYZ (10.f + 0.05f * s, -5.f, 3.f));                           // J
    c.push_back (pcl::PointXYZ (15.f, -10.f, 5.f + 0.3f * s));                           // D
    c.push_back (pcl::PointXYZ (20.f, 10.f + 0.5f * s, s == 2 ? 3.5f : 3.f));            // O
    return c;
  };
  for (bool on : {true, false})
  {
    Filter f;
    f.setTrackSupport (on);
    EXPECT_TRUE (f.getTrackSupport () == on);
    EXPECT_TRUE (step (f, scan (0)).empty ());
    EXPECT_TRUE (step (f, scan (1)).empty ());
    const auto kept = step (f, scan (2));
    if (on)
    {
      EXPECT_EQ (kept, (pcl::Indices{0}));
      EXPECT_EQ (f.getLastReasons ()[0], Filter::AlongTrack);
    }
    else
      EXPECT_TRUE (kept.empty ());
  }
  // T's track with its first two returns more than P = 5 scans old no longer counts.
  Filter g;
  step (g, scan (0));
  step (g, scan (1));
  for (int s = 0; s < 5; ++s)
    step (g, Cloud ());
  Cloud late;
  late.push_back (pcl::PointXYZ (20.f, 0.5f * 7, 3.f));  // where T would be at scan 7
  EXPECT_TRUE (step (g, late).empty ());
}

TEST (RangeAwareTemporalFilter, R11KeepsAReturnThatMovesWithTheSensor)
{
  // The sensor speeds up along x (0.25 s^2 m at scan s: no constant pace, so R10 finds no track).
  // A lone return 2.5 m from it at one place of its frame, as a car's hood gives, is removed while
  // fewer than P = 5 scans have passed since its first sighting, then kept by R11; with R11 off,
  // never.
  auto at = [] (int s, const Eigen::Vector3f &local) {
    Cloud c;
    const Eigen::Vector3f origin (0.25f * s * s, 0.f, 0.f);
    const Eigen::Vector3f p = origin + local;
    c.push_back (pcl::PointXYZ (p.x (), p.y (), p.z ()));
    c.sensor_origin_ = Eigen::Vector4f (origin.x (), origin.y (), origin.z (), 0.f);
    return c;
  };
  const Eigen::Vector3f hood (2.5f, 0.5f, -0.9f);
  for (bool on : {true, false})
  {
    Filter f;
    f.setMountSupport (on);
    EXPECT_TRUE (f.getMountSupport () == on);
    for (int s = 0; s < 8; ++s)
    {
      const auto kept = step (f, at (s, hood));
      EXPECT_EQ (kept.size (), on && s >= 5 ? 1u : 0u) << s;
      EXPECT_EQ (f.getLastReasons ()[0], on && s >= 5 ? Filter::Mounted : Filter::Unsupported) << s;
    }
  }
  // Seen once, then again at scan 5: 35 m out, the firing grid drifts by rho dA = 0.12 m, R(rho)
  // is 0.37 m. At 0.05 m from the first sighting the return is kept, at 0.2 m removed, and not
  // when the first sighting is older than tau_forget (50 scans).
  const Eigen::Vector3f far (0.f, 35.f, 1.f);
  auto again = [&] (float shift, int later) {
    Filter f;
    step (f, at (0, far));
    for (int s = 1; s < later; ++s)
      step (f, at (s, Eigen::Vector3f (0.f, 0.f, 50.f)));  // the scans between see only sky far up
    return step (f, at (later, far + Eigen::Vector3f (shift, 0.f, 0.f))).size ();
  };
  EXPECT_EQ (again (0.05f, 5), 1u);
  EXPECT_EQ (again (0.2f, 5), 0u);
  EXPECT_EQ (again (0.05f, 55), 0u);
  // A sensor that has not moved: the same place of its frame is the same place of the world,
  // which is R3's to confirm; with R3 off, R11 does not keep it.
  Filter still;
  still.setConfirmation (false);
  Cloud one;
  one.push_back (polar (10.0, 30.0, 2.0));
  for (int s = 0; s < 8; ++s)
    EXPECT_TRUE (step (still, one).empty ()) << s;
}

TEST (RangeAwareTemporalFilter, WithoutTemporalMemoryEachScanIsJudgedAsByANewFilter)
{
  // The wire of R3's case: with memory it is confirmed at scan 5; without, never.
  const pcl::PointXYZ wire = polar (20.0, 45.0, 3.0);
  Cloud one;
  one.push_back (wire);
  Filter with, without;
  without.setTemporalMemory (false);
  EXPECT_TRUE (with.getTemporalMemory ());
  EXPECT_FALSE (without.getTemporalMemory ());
  for (int s = 0; s < 8; ++s)
  {
    const auto a = step (with, one), b = step (without, one);
    EXPECT_TRUE (b.empty ()) << s;
    if (s >= 5)
    {
      EXPECT_EQ (a, (pcl::Indices{0})) << s;
    }
  }
  // A scene of rings and lone returns moving between scans: every scan as a new filter judges it.
  Filter seq;
  seq.setTemporalMemory (false);
  for (int s = 0; s < 6; ++s)
  {
    Cloud c;
    wall (c, 10.0 + s, 0.0, 30.0);
    wall (c, 25.0, 40.0 + 2.0 * s, 60.0);
    for (int i = 0; i < 5; ++i)
      c.push_back (polar (15.0 + 2.0 * i, 100.0 + 10.0 * i, 1.0 + 0.3 * s));
    Filter fresh;
    EXPECT_EQ (step (seq, c), step (fresh, c)) << s;
  }
  // The factory: --independent-scans, or a buffer of one scan, means no memory.
  arcfilter::FilterConfig cfg;
  auto ratf = [&] { return std::dynamic_pointer_cast<arcfilter::RangeAwareTemporalFilter<arcfilter::PointXYZIL>> (arcfilter::makeFilter (cfg)); };
  EXPECT_TRUE (ratf ()->getTemporalMemory ());
  cfg.buffer_scans = 1;
  EXPECT_FALSE (ratf ()->getTemporalMemory ());
  cfg.buffer_scans = 2;
  cfg.independent_scans = true;
  EXPECT_FALSE (ratf ()->getTemporalMemory ());
}
