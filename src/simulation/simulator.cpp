// The flight simulator: scans, arc injection, PCD + manifest output.
#define PCL_NO_PRECOMPILE
#include <arcfilter/simulation/simulator.h>
#include <arcfilter/io/pcd_sequence_writer.h>


#include <algorithm>
#include <map>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <thread>
#include <unordered_set>

namespace arcfilter
{
namespace simulation
{
namespace
{
  constexpr std::uint64_t kStreamScan = 1ull << 56;
  constexpr std::uint64_t kStreamArcObservation = 5ull << 56;

  inline double quantize (double v, double q) { return std::round (v / q) * q; }
}

Simulator::Simulator (const SimulationConfig &config) : config_ (config), sensor_ (LidarModel::named (config.sensor))
{
  if (config_.environment < 1 || config_.environment > 3)
    throw std::invalid_argument ("--env must be 1, 2 or 3");
  if (!(config_.speed >= 0.1 && config_.speed <= 3.0))
    throw std::invalid_argument ("--speed must be in [0.1, 3] m/s");
  if (config_.threads < 1)
    config_.threads = 1;
  environment_ = std::make_shared<Environment> (config_.environment);
  scans_ = config_.scans > 0 ? config_.scans : environment_->getDefaultScans ();
  config_.scans = scans_;

  ArcModel::Parameters arc;
  if (config_.arc_rate >= 0.0)
    arc.rate = config_.arc_rate;
  config_.arc_rate = arc.rate;
  arc.stddev = config_.arc_stddev;
  arc.scan_period = kScanPeriod;
  arc_model_ = std::make_shared<ArcModel> (arc, config_.seed);

  const Environment &env = *environment_;
  Flight::Plan plan;
  plan.home = env.getHome ();
  plan.contact = env.getContactPoint ();
  plan.inspection_length = env.getInspectionLength ();
  plan.cruise_clearance = env.getId () == 2 ? 1.8 : 4.0;
  plan.hover_clearance = env.getId () == 2 ? 1.0 : 1.2;
  const Environment *e = environment_.get ();
  plan.conductor_height = [e] (double x) { return e->targetWireHeight (x) + 0.0165; };
  if (config_.mount.empty ())
    config_.mount = config_.sensor == "vlp16" ? "side" : config_.sensor == "mid360" ? "inverted"
                  : config_.sensor == "avia" ? "down" : "upright";
  plan.mount = config_.mount;
  flight_ = std::make_shared<Flight> (plan, config_.speed, scans_ * kScanPeriod, config_.seed);
}

Pose
Simulator::quantizedPose (int index) const
{
  // VIEWPOINT is printed with 6 significant digits: hold the pose at what the file will say
  Pose p = flight_->poseAt (index * kScanPeriod);
  for (int k = 0; k < 3; ++k)
    p.translation[k] = static_cast<float> (quantize (p.translation[k], 1e-4));
  const Eigen::Quaternionf qf = p.rotation.cast<float> ();
  p.rotation = qf.cast<double> ();
  return p;
}

ArcEmission
Simulator::emissionAt (int slot) const
{
  ArcEmission e;
  if (!config_.arcs || slot < 0)
    return e;
  const Eigen::Vector3d p = flight_->positionAt (slot * kScanPeriod);
  double d;
  const Eigen::Vector3d c = environment_->nearestEnergizedPoint (p, d);
  e.active = d < config_.arc_distance;
  e.point = c;
  return e;
}

SimulatedScan
Simulator::simulateScan (int index) const
{
  if (index < 0 || index >= scans_)
    throw std::out_of_range ("scan index out of range");
  SimulatedScan out;
  out.index = index;
  out.stamp = index * kScanPeriod;
  out.phase = flight_->phaseAt (out.stamp);
  out.pose = quantizedPose (index);
  out.arcing = emissionAt (index).active;

  std::vector<BeamReturn> beams;
  Random rng (config_.seed, kStreamScan | static_cast<std::uint64_t> (index));
  const auto dirs = sensor_.directions (index);
  sensor_.scan (environment_->getScene (), out.pose, *dirs, rng, beams);
  std::vector<std::uint64_t> ids (beams.size (), 0);

  if (config_.arcs)
  {
    const Scene &scene = environment_->getScene ();
    // A pattern that never repeats is made anew for each slot asked about; once per slot.
    std::map<int, std::shared_ptr<const Lidar::Directions> > slot_patterns;
    auto accept = [&] (int slot, const Eigen::Vector3d &p) {
      if (p.z () < environment_->groundHeight (p.x (), p.y ()) + 0.05)
        return false;
      const Pose pose = quantizedPose (slot);
      const Eigen::Vector3d ps = pose.toSensor (p);
      int ray;
      double range;
      auto &slot_dirs = slot_patterns[slot];
      if (!slot_dirs)
        slot_dirs = slot == index ? dirs : sensor_.directions (slot);
      if (!sensor_.nearestRay (ps, *slot_dirs, ray, range))
        return false;
      // visible: nothing real in front of it along its ray
      const Eigen::Vector3f d = (pose.rotation.cast<float> () * (*slot_dirs)[ray]);
      RayHit hit;
      return !scene.intersect (pose.translation.cast<float> (), d, static_cast<float> (range), 0.005f, 1.5e-3f, hit);
    };
    auto emission = [this] (int slot) { return emissionAt (slot); };
    const IntensityModel &im = sensor_.getIntensityModel ();
    std::vector<bool> replaced_real (beams.size (), false);
    for (const ArcParticle &a : arc_model_->aliveAt (index, emission, accept))
    {
      const Eigen::Vector3d ps = out.pose.toSensor (arc_model_->positionAt (a, index));
      int ray;
      double range;
      if (!sensor_.nearestRay (ps, *dirs, ray, range))
        continue;
      Random prng (config_.seed, kStreamArcObservation ^ (a.id << 4) ^ static_cast<std::uint64_t> (index - a.birth_scan));
      const double refl = a.reflectance * std::exp (0.2 * prng.normal () - 0.02);
      const double p = IntensityModel::power (refl, a.cos_incidence, range);
      const double measured = range + sensor_.getModel ().range_noise * prng.normal ();
      if (!(prng.uniform () < im.detectionProbability (p)))
        continue;
      BeamReturn &b = beams[ray];
      if (b.range > 0.f && b.range <= measured)
        continue;   // occluded by a real return or a nearer particle on the same ray
      if (b.range > 0.f && b.label == LABEL_REAL)
        replaced_real[ray] = true;
      b.range = static_cast<float> (measured);
      b.intensity = im.intensity (p);
      b.label = LABEL_ARC;
      ids[ray] = a.id;
    }
    out.occluded_real = static_cast<int> (std::count (replaced_real.begin (), replaced_real.end (), true));
  }

  auto &cloud = out.cloud;
  cloud.points.reserve (14000);
  for (std::size_t k = 0; k < beams.size (); ++k)
  {
    const BeamReturn &b = beams[k];
    if (!(b.range > 0.f))
      continue;
    const Eigen::Vector3f p = (*dirs)[k] * b.range;
    cloud.points.emplace_back (p.x (), p.y (), p.z (), b.intensity, b.label);
    if (b.label == LABEL_ARC)
    {
      ++out.arc_points;
      out.arc_ids.push_back (ids[k]);
    }
  }
  cloud.width = static_cast<std::uint32_t> (cloud.points.size ());
  cloud.height = 1;
  cloud.is_dense = true;
  cloud.sensor_origin_ = Eigen::Vector4f (static_cast<float> (out.pose.translation.x ()),
                                          static_cast<float> (out.pose.translation.y ()),
                                          static_cast<float> (out.pose.translation.z ()), 0.f);
  cloud.sensor_orientation_ = out.pose.rotation.cast<float> ();
  return out;
}

std::vector<SimulatedScan>
Simulator::simulateRange (int begin, int end) const
{
  begin = std::max (0, begin);
  end = std::min (end, scans_);
  std::vector<SimulatedScan> out (static_cast<std::size_t> (std::max (0, end - begin)));
  const int workers = std::min<int> (config_.threads, static_cast<int> (out.size ()));
  if (workers <= 1)
  {
    for (int i = begin; i < end; ++i)
      out[i - begin] = simulateScan (i);
    return out;
  }
  std::vector<std::thread> pool;
  std::vector<std::exception_ptr> errors (workers);
  for (int w = 0; w < workers; ++w)
    pool.emplace_back ([&, w] {
      try
      {
        for (int i = begin + w; i < end; i += workers)
          out[i - begin] = simulateScan (i);
      }
      catch (...)
      {
        errors[w] = std::current_exception ();
      }
    });
  for (auto &t : pool)
    t.join ();
  for (auto &e : errors)
    if (e)
      std::rethrow_exception (e);
  return out;
}

ScanSummary
Simulator::summarize (const SimulatedScan &scan)
{
  ScanSummary s;
  s.index = scan.index;
  s.stamp = scan.stamp;
  s.phase = scan.phase;
  s.arcing = scan.arcing;
  s.points = static_cast<int> (scan.cloud.size ());
  s.arc_points = scan.arc_points;
  std::unordered_set<std::uint64_t> all, arc;
  all.reserve (scan.cloud.size () / 2);
  for (const auto &p : scan.cloud.points)
  {
    const Eigen::Vector3d w = scan.pose.toWorld (Eigen::Vector3d (p.x, p.y, p.z));
    const auto key = [] (double v) { return static_cast<std::uint64_t> (static_cast<std::int64_t> (std::floor (v)) + (1 << 20)); };
    const std::uint64_t k = (key (w.x ()) << 42) | (key (w.y ()) << 21) | key (w.z ());
    all.insert (k);
    if (p.label == LABEL_ARC)
      arc.insert (k);
  }
  s.voxels = static_cast<int> (all.size ());
  s.arc_voxels = static_cast<int> (arc.size ());
  return s;
}

nlohmann::json
Simulator::manifest (const std::vector<ScanSummary> &summaries) const
{
  using nlohmann::json;
  const Environment &env = *environment_;
  const auto v3 = [] (const Eigen::Vector3d &v) { return json::array ({v.x (), v.y (), v.z ()}); };
  const ArcModel::Parameters &ap = arc_model_->getParameters ();
  const LidarModel &sp = sensor_.getModel ();
  json j;
  j["generator"] = "pcd_simulate";
  j["format_version"] = 1;
  j["seed"] = config_.seed;
  j["fields"] = json::array ({"x", "y", "z", "intensity", "label"});
  j["labels"] = {{"arc", LABEL_ARC}, {"real", LABEL_REAL}};
  j["frames"] = "points in the sensor frame; VIEWPOINT = sensor pose in the world frame (z up), p_world = R p + t";
  j["environment"] = {{"id", env.getId ()},
                      {"description", env.getDescription ()},
                      {"dimensions_m", v3 (env.getDimensions ())},
                      {"table3_points_per_scan", env.getTargetPointsPerScan ()},
                      {"contact_point", v3 (env.getContactPoint ())},
                      {"home", v3 (env.getHome ())}};
  j["sensor"] = {{"model", sp.name},
                 {"description", sp.description},
                 {"mount", config_.mount},
                 {"rate_hz", 1.0 / kScanPeriod},
                 {"max_range_m", sp.max_range},
                 {"min_range_m", sp.min_range},
                 {"range_noise_m", sp.range_noise},
                 {"divergence_rad", sp.divergence}};
  if (sp.pattern == LidarModel::Pattern::Spinning)
  {
    j["sensor"]["pattern"] = "spinning";
    j["sensor"]["lasers"] = sp.elevations_deg.size ();
    j["sensor"]["elevations_deg"] = sp.elevations_deg;
    j["sensor"]["azimuth_step_deg"] = sp.azimuth_step_deg;
    if (!sp.azimuth_offsets_deg.empty ())
      j["sensor"]["azimuth_offsets_deg"] = sp.azimuth_offsets_deg;
  }
  else
  {
    j["sensor"]["pattern"] = sp.pattern == LidarModel::Pattern::Rosette ? "rosette (non-repetitive)" : "band (non-repetitive)";
    j["sensor"]["points_per_scan"] = sp.points_per_scan;
    j["sensor"]["lines"] = sp.lines;
  }
  j["flight"] = {{"speed_mps", config_.speed},
                 {"scans", scans_},
                 {"duration_s", scans_ * kScanPeriod},
                 {"mission_duration_s", flight_->getMissionDuration ()}};
  j["arcs"] = {{"enabled", config_.arcs},
               {"rate_per_s", ap.rate},
               {"arc_distance_m", config_.arc_distance},
               {"burst_window_s", ap.burst_window},
               {"burst_probability", ap.burst_probability},
               {"stddev_m", v3 (ap.stddev)},
               {"mean_offset_m", v3 (ap.mean_offset)},
               {"max_distance_m", ap.max_distance},
               {"lifetime_pmf", ap.lifetime_pmf},
               {"mean_lifetime_s", arc_model_->meanLifetimeScans () * kScanPeriod},
               {"jitter_m", ap.jitter}};
  json scans = json::array ();
  long long points = 0, arc_points = 0, voxels = 0, arc_voxels = 0;
  char name[32];
  for (const ScanSummary &s : summaries)
  {
    std::snprintf (name, sizeof (name), "%06d.pcd", s.index);
    scans.push_back ({{"file", name},
                      {"stamp", s.stamp},
                      {"phase", phaseName (s.phase)},
                      {"arcing", s.arcing},
                      {"points", s.points},
                      {"arc_points", s.arc_points},
                      {"voxels", s.voxels},
                      {"arc_voxels", s.arc_voxels}});
    points += s.points;
    arc_points += s.arc_points;
    voxels += s.voxels;
    arc_voxels += s.arc_voxels;
  }
  j["totals"] = {{"scans", summaries.size ()},
                 {"points", points},
                 {"arc_points", arc_points},
                 {"mean_points_per_scan", summaries.empty () ? 0.0 : double (points) / summaries.size ()},
                 {"voxel_size_m", 1.0},
                 {"voxels", voxels},
                 {"arc_voxels", arc_voxels},
                 {"arc_voxel_share", voxels > 0 ? double (arc_voxels) / double (voxels) : 0.0}};
  j["scans"] = std::move (scans);
  return j;
}

bool
Simulator::writeSequence (const std::string &directory, const std::function<void (int, int)> &progress,
                          std::string &error) const
{
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories (directory, ec);
  if (ec || !fs::is_directory (directory))
  {
    error = "cannot create output directory '" + directory + "'" + (ec ? ": " + ec.message () : "");
    return false;
  }
  {
    const fs::path probe = fs::path (directory) / ".pcd_simulate_write_test";
    std::ofstream f (probe);
    if (!f)
    {
      error = "output directory '" + directory + "' is not writable";
      return false;
    }
    f.close ();
    fs::remove (probe, ec);
  }
  std::vector<ScanSummary> summaries;
  summaries.reserve (scans_);
  const int chunk = std::max (8, 4 * config_.threads);
  char name[32];
  for (int begin = 0; begin < scans_; begin += chunk)
  {
    const std::vector<SimulatedScan> batch = simulateRange (begin, std::min (scans_, begin + chunk));
    for (const SimulatedScan &s : batch)
    {
      std::snprintf (name, sizeof (name), "%06d.pcd", s.index);
      const std::string path = (fs::path (directory) / name).string ();
      try
      {
        // Full-precision VIEWPOINT (PCL's writer rounds it to 6 digits). A scan that saw nothing
        // (a scanner looking down from its pad, inside its minimum range) is an empty PCD.
        arcfilter::writePcdBinary (path, s.cloud);
      }
      catch (const std::exception &e)
      {
        error = "cannot write '" + path + "': " + e.what ();
        return false;
      }
      summaries.push_back (summarize (s));
      if (progress)
        progress (s.index + 1, scans_);
    }
  }
  const std::string mpath = (fs::path (directory) / "manifest.json").string ();
  std::ofstream m (mpath);
  if (!m)
  {
    error = "cannot write '" + mpath + "'";
    return false;
  }
  m << manifest (summaries).dump (2) << "\n";
  if (!m)
  {
    error = "cannot write '" + mpath + "'";
    return false;
  }
  return true;
}
}
}
