// Tests of the power-line flight simulator: measured statistics of the generated data
// against the paper's targets, determinism, the noise-free twin, and PCD round trips.
#define PCL_NO_PRECOMPILE
#include <arcfilter/point_types.h>
#include <arcfilter/simulation/arc_model.h>
#include <arcfilter/simulation/simulator.h>

#include <gtest/gtest.h>
#include <pcl/io/pcd_io.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <tuple>

using namespace arcfilter;
using namespace arcfilter::simulation;
namespace fs = std::filesystem;

namespace
{
  std::string
  readFile (const fs::path &p)
  {
    std::ifstream f (p, std::ios::binary);
    return std::string (std::istreambuf_iterator<char> (f), std::istreambuf_iterator<char> ());
  }

  fs::path
  tempDir (const std::string &name)
  {
    const fs::path p = fs::temp_directory_path () / ("arcfilter_test_simulation_" + name + "_" + std::to_string (::getpid ()));
    fs::remove_all (p);
    return p;
  }

  struct ArcPoint
  {
    Eigen::Vector3d world;
    std::uint64_t id;
    int scan;
    float intensity;
  };

  /** Arc points (world frame) of every scan of the flight in which arcs can exist. */
  std::vector<ArcPoint>
  flightArcs (const Simulator &sim, std::vector<float> *real_intensity = nullptr)
  {
    std::vector<int> indices;
    for (int i = 0; i < sim.scanCount (); ++i)
      for (int k = 0; k < ArcModel::kMaxLifetime; ++k)
        if (sim.emissionAt (i - k).active)
        {
          indices.push_back (i);
          break;
        }
    std::vector<ArcPoint> out;
    // simulate the relevant scans in contiguous runs (parallel inside simulateRange)
    std::size_t k = 0;
    while (k < indices.size ())
    {
      std::size_t e = k;
      while (e + 1 < indices.size () && indices[e + 1] == indices[e] + 1)
        ++e;
      for (const SimulatedScan &s : sim.simulateRange (indices[k], indices[e] + 1))
      {
        std::size_t a = 0;
        for (std::size_t p = 0; p < s.cloud.size (); ++p)
        {
          const auto &q = s.cloud[p];
          if (q.label == LABEL_ARC)
            out.push_back ({s.pose.toWorld (Eigen::Vector3d (q.x, q.y, q.z)), s.arc_ids[a++], s.index, q.intensity});
          else if (real_intensity && p % 7 == 0)
            real_intensity->push_back (q.intensity);
        }
      }
      k = e + 1;
    }
    return out;
  }

  /** Mean nearest-neighbour distance between the 1 m voxel centroids of the accumulated arc points. */
  double
  voxelNearestNeighbour (const std::vector<ArcPoint> &arcs, std::size_t &voxels)
  {
    std::map<std::tuple<int, int, int>, std::pair<Eigen::Vector3d, int>> grid;
    for (const ArcPoint &a : arcs)
    {
      auto it = grid.find ({int (std::floor (a.world.x ())), int (std::floor (a.world.y ())), int (std::floor (a.world.z ()))});
      if (it == grid.end ())
        it = grid.emplace (std::make_tuple (int (std::floor (a.world.x ())), int (std::floor (a.world.y ())),
                                            int (std::floor (a.world.z ()))),
                           std::make_pair (Eigen::Vector3d::Zero ().eval (), 0)).first;
      it->second.first += a.world;
      it->second.second += 1;
    }
    std::vector<Eigen::Vector3d> c;
    for (const auto &g : grid)
      c.push_back (g.second.first / g.second.second);
    voxels = c.size ();
    double sum = 0.0;
    for (std::size_t i = 0; i < c.size (); ++i)
    {
      double best = 1e30;
      for (std::size_t j = 0; j < c.size (); ++j)
        if (i != j)
          best = std::min (best, (c[i] - c[j]).norm ());
      sum += best;
    }
    return c.size () > 1 ? sum / c.size () : 0.0;
  }

  SimulationConfig
  config (int env, std::uint64_t seed, int scans = 0)
  {
    SimulationConfig c;
    c.environment = env;
    c.seed = seed;
    c.scans = scans;
    c.threads = 2;
    return c;
  }
}

namespace
{
  /** Env 1, seed 1, the whole default flight, simulated once for several tests. */
  const std::vector<SimulatedScan> &
  env1Flight ()
  {
    static const std::vector<SimulatedScan> scans = [] {
      Simulator sim (config (1, 1));
      return sim.simulateRange (0, sim.scanCount ());
    } ();
    return scans;
  }

  std::vector<ArcPoint>
  arcsOf (const std::vector<SimulatedScan> &scans, std::vector<float> *real_intensity = nullptr)
  {
    std::vector<ArcPoint> out;
    for (const SimulatedScan &s : scans)
    {
      std::size_t a = 0;
      for (std::size_t p = 0; p < s.cloud.size (); ++p)
      {
        const auto &q = s.cloud[p];
        if (q.label == LABEL_ARC)
          out.push_back ({s.pose.toWorld (Eigen::Vector3d (q.x, q.y, q.z)), s.arc_ids[a++], s.index, q.intensity});
        else if (real_intensity && s.index % 10 == 0 && p % 7 == 0)
          real_intensity->push_back (q.intensity);
      }
    }
    return out;
  }
}

// ----------------------------------------------------------------- building blocks

TEST (Random, PortableAndIndependentStreams)
{
  Random a (42, 7), b (42, 7), c (42, 8);
  std::uint64_t x = a.next ();
  EXPECT_EQ (x, b.next ());
  EXPECT_NE (x, c.next ());
  // moments of the home-made normal: 200k draws, mean within 0.01, std within 0.01
  Random r (1, 1);
  double s = 0, s2 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i)
  {
    const double v = r.normal ();
    s += v;
    s2 += v * v;
  }
  EXPECT_NEAR (s / n, 0.0, 0.01);
  EXPECT_NEAR (std::sqrt (s2 / n - (s / n) * (s / n)), 1.0, 0.01);
}

TEST (Lidar, Vlp16RayPatternAndNearestRay)
{
  Lidar sensor;
  const auto dirs = sensor.directions (0);
  EXPECT_EQ (sensor.rays (), 16 * 1800);
  // laser 0 is -15 deg, laser 15 is +15 deg
  EXPECT_NEAR (std::asin ((*dirs)[0].z ()) * 180.0 / M_PI, -15.0, 1e-4);
  EXPECT_NEAR (std::asin ((*dirs)[15].z ()) * 180.0 / M_PI, 15.0, 1e-4);
  int ray;
  double range;
  ASSERT_TRUE (sensor.nearestRay (Eigen::Vector3d (10, 0, 0), *dirs, ray, range));
  EXPECT_TRUE (ray % 16 == 7 || ray % 16 == 8);   // -1 and +1 deg lasers are equally near 0 deg
  EXPECT_FALSE (sensor.nearestRay (Eigen::Vector3d (10, 0, 5), *dirs, ray, range));   // 26.6 deg up
  EXPECT_FALSE (sensor.nearestRay (Eigen::Vector3d (120, 0, 0), *dirs, ray, range));  // beyond 100 m
  EXPECT_EQ (sensor.directions (7), dirs);  // the same every turn
}

// Every model: the nearest ray to one of its own directions is that direction; spinning tables
// are the published ones; non-repetitive patterns fire other directions every scan.
TEST (Lidar, EveryModelFindsItsOwnRaysAndOnlyNonRepetitiveOnesChange)
{
  for (const std::string &name : LidarModel::names ())
  {
    SCOPED_TRACE (name);
    const Lidar sensor (LidarModel::named (name));
    const auto a = sensor.directions (0), b = sensor.directions (1);
    ASSERT_EQ (static_cast<int> (a->size ()), sensor.rays ());
    for (int k = 0; k < sensor.rays (); k += 997)
    {
      int ray;
      double range;
      ASSERT_TRUE (sensor.nearestRay (20.0 * (*a)[k].cast<double> (), *a, ray, range)) << k;
      EXPECT_GT ((*a)[ray].dot ((*a)[k]), 1.0f - 1e-6f) << k;  // itself, or one on top of it
      EXPECT_NEAR (range, 20.0, 1e-4);
    }
    std::size_t same = 0;
    for (std::size_t k = 0; k < a->size (); ++k)
      same += (*a)[k].isApprox ((*b)[k], 1e-6f);
    EXPECT_EQ (same == a->size (), sensor.repeats ());
  }
  const LidarModel vlp32 = LidarModel::named ("vlp32"), hdl64 = LidarModel::named ("hdl64");
  EXPECT_EQ (vlp32.elevations_deg.size (), 32u);
  EXPECT_EQ (*std::min_element (vlp32.elevations_deg.begin (), vlp32.elevations_deg.end ()), -25.0);
  EXPECT_EQ (*std::max_element (vlp32.elevations_deg.begin (), vlp32.elevations_deg.end ()), 15.0);
  EXPECT_EQ (hdl64.elevations_deg.size (), 64u);
  EXPECT_NEAR (hdl64.elevations_deg[1] - hdl64.elevations_deg[0], -1.0 / 3.0, 1e-12);
  EXPECT_NEAR (hdl64.elevations_deg[63] - hdl64.elevations_deg[62], -0.5, 1e-12);
  EXPECT_THROW (LidarModel::named ("hdl32"), std::invalid_argument);
}

TEST (Scene, ThinWireIsHitByTheBeamFootprint)
{
  Scene scene;
  // a 16.5 mm radius conductor 30 m away along x, lying along z, offset 4 cm sideways
  scene.addCapsule (Eigen::Vector3f (30, 0.04f, -5), Eigen::Vector3f (30, 0.04f, 5), 0.0165f, Material::Conductor);
  scene.build (0.155f);
  RayHit hit;
  // centre ray misses the wire by 2.35 cm, but the footprint (5 mm + 30 m * 1.5 mrad = 5 cm) covers it
  ASSERT_TRUE (scene.intersect (Eigen::Vector3f::Zero (), Eigen::Vector3f::UnitX (), 100.f, 0.005f, 1.5e-3f, hit));
  EXPECT_NEAR (hit.range, 30.f, 0.05f);
  EXPECT_LT (hit.coverage, 1.f);
  // with no divergence the centre ray misses it
  EXPECT_FALSE (scene.intersect (Eigen::Vector3f::Zero (), Eigen::Vector3f::UnitX (), 100.f, 0.f, 0.f, hit));
}

TEST (ArcModel, StandaloneTableIDistributionAndLifetime)
{
  // Without a sensor the model reproduces Table I's spreads and the 0.26 s lifetime directly.
  ArcModel::Parameters p;
  p.rate = 40.0;
  ArcModel model (p, 5);
  ArcEmission e;
  e.active = true;
  e.point = Eigen::Vector3d (1, 2, 23);
  std::vector<Eigen::Vector3d> off;
  double life = 0;
  int n = 0, max_life = 0, min_life = 10;
  for (int slot = 0; slot < 4000; ++slot)
    for (const ArcParticle &a : model.bornAt (slot, e))
    {
      off.push_back (a.position - e.point);
      EXPECT_LE (off.back ().norm (), 39.71 + 1e-9);
      life += a.lifetime;
      max_life = std::max (max_life, a.lifetime);
      min_life = std::min (min_life, a.lifetime);
      ++n;
    }
  ASSERT_GT (n, 10000);
  Eigen::Vector3d m = Eigen::Vector3d::Zero (), v = Eigen::Vector3d::Zero ();
  for (const auto &o : off)
    m += o;
  m /= n;
  for (const auto &o : off)
    v += (o - m).cwiseAbs2 ();
  v /= n;
  // truncation at 39.71 m trims the tails (most along x, measured 13.2): tolerance 4 %, 6 % on x
  EXPECT_NEAR (std::sqrt (v.x ()), 13.77, 0.06 * 13.77);
  EXPECT_NEAR (std::sqrt (v.y ()), 12.29, 0.04 * 12.29);
  EXPECT_NEAR (std::sqrt (v.z ()), 8.81, 0.04 * 8.81);
  EXPECT_NEAR (0.1 * life / n, 0.26, 0.015);
  EXPECT_EQ (min_life, 1);
  EXPECT_EQ (max_life, 4);
  // bursts: roughly half of the windows emit
  int on = 0;
  for (int w = 0; w < 2000; ++w)
    on += model.burstActive (5 * w) ? 1 : 0;
  EXPECT_NEAR (on / 2000.0, 0.5, 0.05);
  // pure function of (seed, slot)
  const auto a1 = model.bornAt (77, e), a2 = model.bornAt (77, e);
  ASSERT_EQ (a1.size (), a2.size ());
  for (std::size_t k = 0; k < a1.size (); ++k)
    EXPECT_EQ (a1[k].position, a2[k].position);
}

// ----------------------------------------------------------------- flight

TEST (Flight, MissionPhasesAndSpeed)
{
  for (double speed : {0.5, 1.0})
  {
    SimulationConfig c = config (1, 3);
    c.speed = speed;
    Simulator sim (c);
    const Flight &f = sim.getFlight ();
    std::set<FlightPhase> seen;
    double max_speed = 0.0;
    for (int i = 0; i + 1 < sim.scanCount (); ++i)
    {
      seen.insert (f.phaseAt (i * 0.1));
      const FlightPhase ph = f.phaseAt (i * 0.1);
      if (ph == FlightPhase::Approach || ph == FlightPhase::Inspection || ph == FlightPhase::Insertion)
        max_speed = std::max (max_speed, (f.positionAt ((i + 1) * 0.1) - f.positionAt (i * 0.1)).norm () / 0.1);
    }
    EXPECT_EQ (seen.size (), 6u) << "all mission phases of Sec. III-A at " << speed << " m/s";
    EXPECT_NEAR (max_speed, speed, 0.02);
    // the drone sits on the target conductor during the inspection
    const Eigen::Vector3d contact = sim.getEnvironment ().getContactPoint ();
    bool landed = false;
    for (int i = 0; i < sim.scanCount (); ++i)
      if (f.phaseAt (i * 0.1) == FlightPhase::Inspection && (f.positionAt (i * 0.1) - contact).norm () < 0.5)
        landed = true;
    EXPECT_TRUE (landed);
  }
  // the vertical mount: the spin axis (sensor z) is horizontal
  Simulator sim (config (2, 1));
  const Pose p = sim.getFlight ().poseAt (60.0);
  EXPECT_LT (std::fabs ((p.rotation * Eigen::Vector3d::UnitZ ()).z ()), 0.05);
}

// ----------------------------------------------------------------- measured statistics

TEST (Simulation, PointsPerScanFollowTableIII)
{
  // Mean over every 12th scan of the default flight, tolerance +-4 % of Table III
  // (measured: env 1 ~11.9k, env 2 ~12.5k, env 3 ~11.4k).
  for (int env = 1; env <= 3; ++env)
  {
    Simulator sim (config (env, 11));
    double sum = 0;
    int n = 0;
    std::vector<int> counts;
    for (int i = 0; i < sim.scanCount (); i += 12)
    {
      const int c = static_cast<int> (sim.simulateScan (i).cloud.size ());
      counts.push_back (c);
      sum += c;
      ++n;
    }
    const double target = sim.getEnvironment ().getTargetPointsPerScan ();
    EXPECT_NEAR (sum / n, target, 0.04 * target) << "env " << env;
    std::sort (counts.begin (), counts.end ());
    // the middle 80 % of the scans lies in 7.5k-16k (fewer while the nose points across the line)
    EXPECT_GT (counts[counts.size () / 10], 7500) << "env " << env;
    EXPECT_LT (counts[counts.size () * 9 / 10], 16000) << "env " << env;
  }
}

TEST (Simulation, SceneExtentFollowsTableIII)
{
  // the structured site (pylons, wires, vegetation) spans Table III's height; its footprint is by construction
  for (int env = 1; env <= 3; ++env)
  {
    Simulator sim (config (env, 1));
    const Environment &e = sim.getEnvironment ();
    double top = -1e9;
    for (const Wire &w : e.getWires ())
      for (const auto &p : w.points)
        top = std::max (top, p.z ());
    double low = 1e9;
    for (double x = -0.5 * e.getDimensions ().x (); x <= 0.5 * e.getDimensions ().x (); x += 1.0)
      for (double y = -0.5 * e.getDimensions ().y (); y <= 0.5 * e.getDimensions ().y (); y += 1.0)
        low = std::min (low, e.groundHeight (x, y));
    // wires sit below the pylon tops: height to the highest wire within 10 % of Table III
    EXPECT_NEAR (top - low, e.getDimensions ().z (), 0.1 * e.getDimensions ().z ()) << "env " << env;
  }
}

TEST (Simulation, ArcStatisticsMatchSectionIIIB)
{
  // Env 1 default flight, seeds 1 (whole flight) and 2 (the scans where arcs can exist), pooled.
  // Targets and tolerances:
  //  - arc returns only while the drone is near the energized conductor;
  //  - nearest-neighbour distance between the accumulated 1 m arc voxels (the paper accumulates raw
  //    points into OctoMap voxels) 3.13 m: mean of the two flights in [2.2, 4.2] m;
  //  - per-axis std of arc points about the contact point, Table I (13.77, 12.29, 8.81): +-25 %;
  //  - lifetime 0.26 s: mean number of scans a particle is seen in 2.2-3.0, never more than 4;
  //  - within 39.71 m of the emission point (+ 12 m: the emission point moves with the drone along the roll);
  //  - intensity: no threshold separates arc from real returns (best Youden J < 0.35).
  std::vector<float> real_intensity;
  const std::vector<ArcPoint> a1 = arcsOf (env1Flight (), &real_intensity);
  Simulator s2 (config (1, 2));
  const std::vector<ArcPoint> a2 = flightArcs (s2);
  ASSERT_GT (a1.size (), 60u);
  ASSERT_GT (a2.size (), 60u);
  const Eigen::Vector3d contact = s2.getEnvironment ().getContactPoint ();
  std::map<std::uint64_t, int> seen;
  for (const auto *arcs : {&a1, &a2})
    for (const ArcPoint &a : *arcs)
    {
      bool active = false;
      for (int back = 0; back < ArcModel::kMaxLifetime; ++back)
        active = active || s2.emissionAt (a.scan - back).active;   // same flight plan for every seed
      EXPECT_TRUE (active) << "arc point in scan " << a.scan;
      EXPECT_LT ((a.world - contact).norm (), 39.71 + 12.0 + 1.0);
      seen[(arcs == &a2 ? (1ull << 60) : 0ull) ^ a.id] += 1;
    }

  std::size_t v1 = 0, v2 = 0;
  const double nn = 0.5 * (voxelNearestNeighbour (a1, v1) + voxelNearestNeighbour (a2, v2));
  std::cout << "arc NN (1 m voxel centroids) " << nn << " m over " << 0.5 * (v1 + v2) << " voxels per flight\n";
  EXPECT_GT (nn, 2.2);
  EXPECT_LT (nn, 4.2);

  std::vector<ArcPoint> pooled = a1;
  pooled.insert (pooled.end (), a2.begin (), a2.end ());
  Eigen::Vector3d m = Eigen::Vector3d::Zero (), v = Eigen::Vector3d::Zero ();
  for (const ArcPoint &a : pooled)
    m += a.world - contact;
  m /= pooled.size ();
  for (const ArcPoint &a : pooled)
    v += (a.world - contact - m).cwiseAbs2 ();
  v /= pooled.size ();
  const Eigen::Vector3d sd = v.cwiseSqrt ();
  std::cout << "arc spread std " << sd.transpose () << " m (Table I: 13.77 12.29 8.81), mean offset "
            << m.transpose () << " over " << pooled.size () << " points\n";
  EXPECT_NEAR (sd.x (), 13.77, 0.25 * 13.77);
  EXPECT_NEAR (sd.y (), 12.29, 0.25 * 12.29);
  EXPECT_NEAR (sd.z (), 8.81, 0.25 * 8.81);

  double life = 0;
  int longest = 0;
  for (const auto &e : seen)
  {
    life += e.second;
    longest = std::max (longest, e.second);
  }
  life /= seen.size ();
  std::cout << "arc lifetime " << life << " scans = " << 0.1 * life << " s over " << seen.size () << " particles\n";
  EXPECT_GT (life, 2.2);
  EXPECT_LT (life, 3.0);
  EXPECT_LE (longest, 4);

  std::vector<float> arc_i;
  for (const ArcPoint &a : pooled)
    arc_i.push_back (a.intensity);
  double best_j = 0.0;
  for (int t = 0; t <= 255; ++t)
  {
    const double tpr = std::count_if (arc_i.begin (), arc_i.end (), [t] (float i) { return i < t; }) / double (arc_i.size ());
    const double fpr = std::count_if (real_intensity.begin (), real_intensity.end (), [t] (float i) { return i < t; }) /
                       double (real_intensity.size ());
    best_j = std::max (best_j, std::fabs (tpr - fpr));
  }
  std::cout << "best intensity-threshold Youden J " << best_j << "\n";
  EXPECT_LT (best_j, 0.35);
}

TEST (Simulation, ArcVoxelShareAndRate)
{
  // The arc voxel share of the whole env 1 flight (manifest totals: arc-occupied 1 m voxels per
  // scan / occupied voxels per scan, i.e. per OctoMap update) lies in the paper's band
  // (Table VI 0.0036-0.014 %, Sec. III-B 0.021 %; accepted 0.0018-0.032 %); --arc-rate scales the arcs.
  Simulator sim (config (1, 1));
  std::vector<ScanSummary> sums;
  for (const SimulatedScan &s : env1Flight ())
    sums.push_back (Simulator::summarize (s));
  const nlohmann::json m = sim.manifest (sums);
  const double share = m["totals"]["arc_voxel_share"].get<double> ();
  std::cout << "env 1 arc voxel share " << 100.0 * share << " % (" << m["totals"]["arc_voxels"] << " of "
            << m["totals"]["voxels"] << ")\n";
  EXPECT_GT (share, 0.000018);
  EXPECT_LT (share, 0.00032);
  EXPECT_EQ (m["totals"]["scans"].get<int> (), 1160);

  SimulationConfig c = config (1, 1);
  c.arc_rate = 2.4;   // 4x the default 0.6 /s
  Simulator fast (c);
  const long arcs_default = m["totals"]["arc_points"].get<long> ();
  const long arcs_fast = static_cast<long> (flightArcs (fast).size ());
  EXPECT_GT (arcs_fast, 2.5 * arcs_default);
  EXPECT_LT (arcs_fast, 6.0 * arcs_default);
}

// ----------------------------------------------------------------- determinism and the noise-free twin

TEST (Simulation, SameSeedSameBytesWhateverThreads)
{
  const fs::path a = tempDir ("a"), b = tempDir ("b"), c = tempDir ("c");
  SimulationConfig ca = config (3, 9, 300);
  ca.threads = 1;
  SimulationConfig cb = ca;
  cb.threads = 2;
  SimulationConfig cc = ca;
  cc.seed = 10;
  std::string err;
  ASSERT_TRUE (Simulator (ca).writeSequence (a.string (), {}, err)) << err;
  ASSERT_TRUE (Simulator (cb).writeSequence (b.string (), {}, err)) << err;
  ASSERT_TRUE (Simulator (cc).writeSequence (c.string (), {}, err)) << err;
  int same = 0, differ = 0;
  for (const auto &entry : fs::directory_iterator (a))
  {
    const std::string name = entry.path ().filename ().string ();
    EXPECT_EQ (readFile (entry.path ()), readFile (b / name)) << name;
    same += 1;
    differ += readFile (entry.path ()) != readFile (c / name) ? 1 : 0;
  }
  EXPECT_EQ (same, 301);   // 300 scans (arcs from ~20 s) + manifest.json
  EXPECT_GT (differ, 280); // another seed changes the noise of (almost) every scan
  fs::remove_all (a);
  fs::remove_all (b);
  fs::remove_all (c);
}

TEST (Simulation, NoArcsTwinDiffersOnlyByArcs)
{
  // --no-arcs: the same flight, every real return identical, arc points gone and the real returns
  // they occluded back. Checked on every scan where arcs can exist plus every 50th scan.
  SimulationConfig without = config (1, 1);
  without.arcs = false;
  Simulator sb (without), sa (config (1, 1));
  const std::vector<SimulatedScan> &with = env1Flight ();
  int arc_total = 0, restored = 0, scans_with_arcs = 0, checked = 0;
  std::vector<int> indices;
  for (int i = 0; i < sb.scanCount (); ++i)
    if (sa.emissionAt (i).active || sa.emissionAt (i - 3).active || i % 50 == 0)
      indices.push_back (i);
  for (std::size_t k = 0; k < indices.size (); k += 64)
  {
    const int lo = indices[k], hi = indices[std::min (indices.size () - 1, k + 63)] + 1;
    for (const SimulatedScan &y : sb.simulateRange (lo, hi))
    {
      if (!std::binary_search (indices.begin (), indices.end (), y.index))
        continue;
      const SimulatedScan &x = with[y.index];
      ASSERT_EQ (y.arc_points, 0);
      EXPECT_EQ (x.pose.translation, y.pose.translation);
      std::set<std::tuple<float, float, float, float>> twin;
      for (const auto &p : y.cloud)
        twin.insert ({p.x, p.y, p.z, p.intensity});
      int real = 0;
      for (const auto &p : x.cloud)
        if (p.label == LABEL_REAL)
        {
          ++real;
          EXPECT_TRUE (twin.count ({p.x, p.y, p.z, p.intensity})) << "scan " << y.index;
        }
      EXPECT_EQ (static_cast<int> (y.cloud.size ()), real + x.occluded_real) << "scan " << y.index;
      arc_total += x.arc_points;
      restored += x.occluded_real;
      scans_with_arcs += x.arc_points > 0 ? 1 : 0;
      ++checked;
    }
  }
  EXPECT_EQ (checked, static_cast<int> (indices.size ()));
  EXPECT_GT (arc_total, 60);
  EXPECT_GT (scans_with_arcs, 30);
  std::cout << arc_total << " arc points in " << scans_with_arcs << " scans, " << restored << " of them hid a real return\n";
}

TEST (Simulation, PcdFilesLoadInPcl)
{
  const fs::path dir = tempDir ("pcd");
  SimulationConfig c = config (3, 5, 12);
  Simulator sim (c);
  std::string err;
  ASSERT_TRUE (sim.writeSequence (dir.string (), {}, err)) << err;
  for (int i = 0; i < 12; ++i)
  {
    char name[16];
    std::snprintf (name, sizeof (name), "%06d.pcd", i);
    pcl::PointCloud<PointXYZIL> cloud;
    ASSERT_EQ (pcl::io::loadPCDFile (dir / name, cloud), 0) << name;
    pcl::PCLPointCloud2 blob;
    pcl::PCDReader ().readHeader ((dir / name).string (), blob);
    std::string fields;
    for (const auto &f : blob.fields)
      fields += f.name + " ";
    EXPECT_EQ (fields, "x y z intensity label ");
    const SimulatedScan s = sim.simulateScan (i);
    ASSERT_EQ (cloud.size (), s.cloud.size ());
    EXPECT_NEAR (cloud.sensor_origin_.x (), s.pose.translation.x (), 1e-4);
    EXPECT_NEAR (cloud.sensor_origin_.z (), s.pose.translation.z (), 1e-4);
    EXPECT_NEAR (std::fabs (cloud.sensor_orientation_.dot (s.pose.rotation.cast<float> ())), 1.0, 1e-5);
    EXPECT_EQ (cloud[cloud.size () / 2].label, s.cloud[cloud.size () / 2].label);
    EXPECT_EQ (cloud[cloud.size () / 2].x, s.cloud[cloud.size () / 2].x);
  }
  std::ifstream mf (dir / "manifest.json");
  const nlohmann::json m = nlohmann::json::parse (mf);
  EXPECT_EQ (m["seed"].get<std::uint64_t> (), 5u);
  EXPECT_EQ (m["scans"].size (), 12u);
  EXPECT_EQ (m["scans"][3]["points"].get<int> (), static_cast<int> (sim.simulateScan (3).cloud.size ()));
  fs::remove_all (dir);
}

TEST (Simulation, UnwritableDirectoryIsReported)
{
  Simulator sim (config (1, 1, 2));
  std::string err;
  EXPECT_FALSE (sim.writeSequence ("/proc/arcfilter_cannot_write_here", {}, err));
  EXPECT_FALSE (err.empty ());
  EXPECT_THROW (Simulator (config (4, 1)), std::invalid_argument);
}
