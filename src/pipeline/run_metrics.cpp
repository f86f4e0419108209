#include <arcfilter/pipeline/run_metrics.h>
#include <arcfilter/version.h>

#include <nlohmann/json.hpp>

namespace arcfilter
{
  std::string
  RunMetrics::toJson () const
  {
    nlohmann::ordered_json j;
    j["status"] = status;
    j["error"] = error.empty () ? nlohmann::ordered_json () : nlohmann::ordered_json (error);
    j["tool"] = {{"name", tool}, {"version", ARCFILTER_VERSION}, {"git", ARCFILTER_GIT}};
    j["scans"] = scans;
    j["scans_skipped"] = scans_skipped;
    j["empty_scans"] = empty_scans;
    j["points_in"] = points_in;
    j["points_kept"] = points_kept;
    j["points_removed"] = points_removed;
    j["points_non_finite"] = points_non_finite;
    j["occupied_voxels"] = occupied_voxels;
    j["points_out_of_map_range"] = points_out_of_map_range;
    j["interrupted"] = interrupted;
    j["wall_s"] = wall_s;
    j["map_memory_bytes"] = map_memory_bytes;
    j["peak_rss_kb"] = peak_rss_kb;
    j["io_ms_mean"] = io_ms_mean;
    // The parameters of the filter that ran, and only those, with their effective values.
    auto &f = j["filter"];
    const FilterConfig &c = filter;
    f["type"] = c.type;
    if (c.type == "tprf")
    {
      f["radius"] = c.radius;
      f["k"] = c.k;
      f["beta"] = c.beta >= 0.0 ? c.beta : 0.15 * c.radius;
      f["p_floor"] = c.p_floor;
      f["buffer_scans"] = c.independent_scans ? std::size_t (1) : c.buffer_scans;
      f["batch"] = c.batch;
      f["threads"] = c.threads;
    }
    else if (c.type == "ror")
    {
      f["radius"] = c.radius;
      f["k"] = c.k;
      f["threads"] = c.threads;
    }
    else if (c.type == "lior")
    {
      f["radius"] = c.radius;
      f["k"] = c.k;
      f["intensity_threshold"] = c.intensity_threshold;
      f["range_dependent_threshold"] = c.lior_range_threshold;
    }
    else if (c.type == "dror")
    {
      f["azimuth_resolution_deg"] = c.azimuth_resolution_deg;
      f["radius_multiplier"] = c.dror_multiplier;
      f["min_search_radius"] = c.dror_min_radius;
      f["min_neighbors"] = c.dror_min_neighbors;
    }
    else if (c.type == "dsor")
    {
      f["k"] = c.dsor_k;
      f["std_mul"] = c.dsor_std_mul;
      f["range_mul"] = c.dsor_range_mul;
    }
    else if (c.type == "ratf")
    {
      f["azimuth_resolution_deg"] = c.azimuth_resolution_deg;
      f["ring_spacing_deg"] = c.elevation_step_deg;
      f["spin_axis"] = {c.spin_axis[0], c.spin_axis[1], c.spin_axis[2]};
      f["rings"] = c.rings;
      if (!c.ring_gaps_deg.empty ())
        f["ring_gaps_deg"] = c.ring_gaps_deg;  // [[elevation, gap], ...]
      f["voxel"] = c.ratf_voxel;
      f["temporal_memory"] = !c.independent_scans && c.buffer_scans > 1;  // else each scan on its own
      f["rules"] = {{"R1_support", c.ratf_support},          {"R2_persistence", c.ratf_persistence},
                    {"R3_confirmation", c.ratf_confirmation}, {"R4_free_space", c.ratf_free_space},
                    {"R5_reach", c.ratf_reach},               {"R6_map_support", c.ratf_map_support},
                    {"R6_map_shape", c.ratf_map_shape},       {"R7_weak", c.ratf_weak},
                    {"R8_ring_support", c.ratf_ring_support}, {"R9_gap_support", c.ratf_gap_support},
                    {"R10_track_support", c.ratf_track_support},
                    {"R11_mount_support", c.ratf_mount_support},
                    {"R12_shadow_support", c.ratf_shadow_support}};
      f["k"] = c.ratf_k;
      f["support_kappa"] = c.ratf_support_kappa;
      f["tau_persist_s"] = c.ratf_tau_persist;
      f["scan_rate_hz"] = c.scan_rate;
      f["reach_m"] = c.ratf_reach_m;
      f["weak_intensity"] = c.ratf_weak_intensity;
      f["weak_k"] = c.ratf_weak_k;
      f["weak_reference_range_m"] = c.ratf_weak_reference_range;
    }
    if (!geometry_use.empty ())
    {
      // What the scans showed of the sensor, and whether the filter took it.
      const SensorGeometry &s = geometry;
      auto &g = j["sensor_geometry"];
      g["use"] = geometry_use;
      g["scan"] = geometry_scan;
      g["checks"] = geometry_checks;
      g["ms"] = geometry_ms;
      auto &e = g["epochs"];
      e = nlohmann::ordered_json::array ();
      for (const auto &x : geometry_epochs)
        e.push_back ({{"scan", x.scan}, {"pattern", x.geometry.pattern}, {"azimuth_resolution_deg", x.azimuth_resolution_deg},
                      {"ring_spacing_deg", x.ring_spacing_deg}, {"rings", x.rings}, {"tilt_deg", x.geometry.tilt_deg}});
      g["returns"] = s.returns;
      g["range_p99_m"] = s.range_p99_m;
      if (s.measured)
      {
        g["pattern"] = s.pattern;
        g["spacing_deg"] = s.spacing_deg;
        if (!s.why.empty ())
          g["why"] = s.why;
      }
      if (s.measured && s.pattern == "rings")
      {
        g["spin_axis"] = {s.spin_axis.x (), s.spin_axis.y (), s.spin_axis.z ()};
        g["tilt_deg"] = s.tilt_deg;
        g["azimuth_step_deg"] = s.azimuth_step_deg;
        g["ring_spacing_deg"] = s.ring_spacing_deg;
        g["ring_spacing_p10_p90_deg"] = {s.ring_spacing_p10_deg, s.ring_spacing_p90_deg};
        g["ring_gaps_deg"] = s.ring_gaps_deg;
        g["along_ring_share"] = s.along_ring_share;
        g["chord_flatness"] = s.chord_flatness;
      }
    }
    {
      // Whether the poses were found to register the scans (a filter with memory, poses that do
      // not change), and what was measured.
      const RegistrationCheck &r = registration;
      auto &g = j["registration"];
      g["check"] = c.registered ? "off (--registered)" : RegistrationCheck::name (r.verdict);
      if (r.motion.measured)
      {
        g["scans"] = {r.first, r.last};
        g["displacement_m"] = r.motion.displacement_m;
        g["across_m"] = r.motion.across_m;
        g["tolerance_m"] = r.tolerance_m;
        g["translation_m"] = r.motion.translation_m;
        g["rotation_deg"] = r.motion.rotation_deg;
        g["median_range_m"] = r.motion.median_range_m;
        g["overlap"] = r.motion.overlap;
      }
      if (r.verdict == RegistrationCheck::Verdict::Unregistered)
        g["memory_off_from_scan"] = r.memory_off_from;
      g["pairs_measured"] = r.checks;
    }
    j["octree_resolution"] = octree_resolution;
    j["origin"] = {origin[0], origin[1], origin[2]};
    auto &o = j["options"];
    o = nlohmann::ordered_json::object ();
    for (const auto &opt : options)
      switch (opt.kind)
      {
        case Option::Kind::Flag: o[opt.name] = opt.set; break;
        case Option::Kind::List: o[opt.name] = opt.values; break;
        default: o[opt.name] = opt.values.empty () ? std::string () : opt.values.front ();
      }
    j["inputs"] = {{"count", inputs.size ()}, {"files", inputs}, {"arguments", input_arguments}};
    if (!input_summary.empty ())
      j["inputs"]["summary"] = input_summary;
    auto &t = j["timing_ms"];
    for (std::size_t i = 0; i < static_cast<std::size_t> (Stage::Count); ++i)
    {
      const auto s = static_cast<Stage> (i);
      if (timer.applicable (s) && scans > 0)  // no scan, no time: null, not 0
        t[StageTimer::key (s)] = {{"mean", timer.mean (s)}, {"max", timer.max (s)}};
      else
        t[StageTimer::key (s)] = nullptr;
    }
    // A message may quote bytes of a broken file: invalid UTF-8 is replaced, never a throw.
    return j.dump (2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) + "\n";
  }
}
