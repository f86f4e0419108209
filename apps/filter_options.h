#pragma once

// The options that choose a filter and shape the map, shared by pcd_filter and arcfilter_node
// (whose private parameters are these options by name), so that both mean the same by each.
#include <algorithm>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include <arcfilter/pipeline/pipeline.h>

#include "cli.h"

namespace arcfilter_apps
{
  /** The option values that are not fields of the config (rule lists) until finishFilterOptions(). */
  struct FilterOptionLists
  {
    std::vector<std::string> ratf_without, ratf_with;
    std::string azimuth_resolution = "auto", ring_spacing = "auto";
  };

  /** The filters each filter-specific option acts on; the others act on every filter. */
  inline const std::vector<std::pair<std::string, std::vector<std::string>>> &
  optionFilters ()
  {
    static const std::vector<std::pair<std::string, std::vector<std::string>>> table = {
      {"--radius", {"tprf", "ror", "lior"}},
      {"--k", {"tprf", "ror", "lior"}},
      {"--beta", {"tprf"}},
      {"--p-floor", {"tprf"}},
      {"--batch", {"tprf"}},
      {"--independent-scans", {"ratf", "tprf"}},
      {"--intensity-threshold", {"lior"}},
      {"--lior-range-threshold", {"lior"}},
      {"--azimuth-resolution", {"ratf", "dror"}},
      {"--ring-spacing", {"ratf"}},
      {"--ratf-without", {"ratf"}},
      {"--ratf-with", {"ratf"}},
      {"--ratf-k", {"ratf"}},
      {"--ratf-weak-intensity", {"ratf"}},
      {"--ratf-weak-k", {"ratf"}},
      {"--ratf-weak-reference-range", {"ratf"}},
      {"--ratf-reach", {"ratf"}},
      {"--ratf-tau-persist", {"ratf"}},
    };
    return table;
  }

  /** Whether \a option acts on \a filter. */
  inline bool
  actsOn (const std::string &option, const std::string &filter)
  {
    for (const auto &[name, filters] : optionFilters ())
      if (name == option)
        return std::find (filters.begin (), filters.end (), filter) != filters.end ();
    return true;
  }

  /** The filter's and the map's options, into \a cfg and \a lists. */
  inline void
  addFilterOptions (CLI::App &app, arcfilter::PipelineConfig &cfg, FilterOptionLists &lists)
  {
    auto &f = cfg.filter;
    app.add_option ("--filter", f.type, "Filter: ratf (range-aware temporal, see range_aware_temporal_filter.h), tprf (the paper's), lior, ror, dror (Charron 2018), dsor (Kurup 2021), none")
      ->check (CLI::IsMember ({"ratf", "tprf", "lior", "ror", "dror", "dsor", "none"}))->capture_default_str ();
    app.add_option ("--ratf-without", lists.ratf_without, "ratf ablation: rules to switch off (support, persistence, confirmation, reach, map-support, map-shape, weak, ring-support, gap-support, track-support, mount-support, shadow-support)")
      ->check (CLI::IsMember ({"support", "persistence", "confirmation", "free-space", "reach", "map-support", "map-shape", "weak", "ring-support", "gap-support", "track-support", "mount-support", "shadow-support"}));
    app.add_option ("--ratf-with", lists.ratf_with, "ratf: opt-in rules to switch on (free-space: R4, the veto from past scans' rays; off by default, see docs/filters.md)")
      ->check (CLI::IsMember ({"free-space"}));
    app.add_option ("--ratf-k", f.ratf_k, "ratf: other points of the same scan needed within R(rho)")->check (CLI::Range (1, 100))->capture_default_str ();
    app.add_option ("--ratf-weak-intensity", f.ratf_weak_intensity, "ratf R7: returns below this intensity are weak and need --ratf-weak-k neighbours (sensor units; a white diffuse surface reads 100)")
      ->check (NonNegative ())->capture_default_str ();
    app.add_option ("--ratf-weak-k", f.ratf_weak_k, "ratf R7: other points of the same scan a weak return needs within R(rho)")->check (CLI::Range (1, 100))->capture_default_str ();
    app.add_option ("--ratf-weak-reference-range", f.ratf_weak_reference_range, "ratf R7: for raw (not range-compensated) intensity, the range R_ref at which the threshold holds; it falls as (R_ref/rho)^2 (0: compensated)")
      ->check (NonNegative ())->capture_default_str ();
    app.add_option ("--ratf-reach", f.ratf_reach_m, "ratf: arc reach D_reach, m (returns farther from the sensor are not arcs)")->check (Positive ())->capture_default_str ();
    app.add_option ("--ratf-tau-persist", f.ratf_tau_persist, "ratf: persistence span that confirms a voxel, s (> arc lifetime)")
      ->check (Positive ())->capture_default_str ();
    app.add_option ("--azimuth-resolution", lists.azimuth_resolution, "Sensor azimuth step between firings along a ring, deg (ratf, DROR's alpha), or auto: measured from the first scan (see docs/filters.md; VLP-16 at 10 Hz: 0.2)")
      ->check (AutoOrPositive ())->capture_default_str ();
    app.add_option ("--ring-spacing", lists.ring_spacing, "Sensor elevation step between rings, deg (ratf), or auto: measured from the first scan (VLP-16: 2)")
      ->check (AutoOrPositive ())->capture_default_str ();
    app.add_option ("--radius", f.radius, "Neighbour radius r, m")->check (Positive ())->capture_default_str ();
    app.add_option ("--k", f.k, "Neighbours K")->check (CLI::Range (1, 1000))->capture_default_str ();
    app.add_option ("--beta", f.beta, "TPRF sigmoid softness, m (default 0.15 r)")->check (NonNegative ());
    app.add_option ("--p-floor", f.p_floor, "TPRF minimum keep probability")->check (Within (0.0, 1.0))->capture_default_str ();
    app.add_option ("--buffer-scans", f.buffer_scans, "Scans M in the transient buffer; the map is updated every M scans")
      ->check (CLI::Range (1, 1000))->capture_default_str ();
    app.add_flag ("--batch", f.batch, "The paper's schedule: judge the buffer M scans at a time, then release it");
    app.add_flag ("--independent-scans", f.independent_scans, "Judge each scan on its own, with no memory of earlier scans (ratf, tprf): for frames whose poses do not register them, such as identity poses on a moving vehicle (pcd_filter finds those by itself); --buffer-scans 1 does the same");
    app.add_option ("--intensity-threshold", f.intensity_threshold, "LIOR intensity threshold")->capture_default_str ();
    app.add_flag ("--lior-range-threshold", f.lior_range_threshold, "LIOR: threshold falls as 1/R^2 with range (see lior.h)");
    app.add_option ("--octree-resolution", cfg.octree_resolution, "Map voxel size r_octree, m")
      ->check (Positive ())->capture_default_str ();
    app.add_flag ("--raycast", cfg.raycast, "Clear free space along each ray (OctoMap ray casting: several times the cost of the endpoint updates; see docs/performance.md)");
    app.add_option ("--max-range", cfg.max_range, "Ray length limit for --raycast, m (<= 0: none)")->capture_default_str ();
    app.add_option ("--prob-hit", cfg.prob_hit, "OctoMap hit probability")->check (Within (0.5, 1.0, true, true))->capture_default_str ();
    app.add_option ("--prob-miss", cfg.prob_miss, "OctoMap miss probability")->check (Within (0.0, 0.5, true, true))->capture_default_str ();
    app.add_option ("--clamp-min", cfg.clamp_min, "OctoMap lower clamping threshold")->check (Within (0.0, 1.0, true, true))->capture_default_str ();
    app.add_option ("--clamp-max", cfg.clamp_max, "OctoMap upper clamping threshold")->check (Within (0.0, 1.0, true, true))->capture_default_str ();
  }

  /** After parsing: the checks across options and the rule lists applied to \a cfg. Returns why
    * the options are refused (for usageError()), or "". */
  inline std::string
  finishFilterOptions (const CLI::App &app, arcfilter::PipelineConfig &cfg, const FilterOptionLists &lists)
  {
    auto &f = cfg.filter;
    f.ratf_voxel = cfg.octree_resolution;  // ratf confirms voxels of the map's grid
    f.azimuth_given = lists.azimuth_resolution != "auto";
    if (f.azimuth_given)
      f.azimuth_resolution_deg = std::stod (lists.azimuth_resolution);
    f.ring_spacing_given = lists.ring_spacing != "auto";
    if (f.ring_spacing_given)
      f.elevation_step_deg = std::stod (lists.ring_spacing);
    if (!(cfg.clamp_min < cfg.clamp_max))
      return "--clamp-min must be below --clamp-max";
    // Every option acts on the chosen filter or is refused: a --radius that ratf never reads would
    // let a user believe they tuned it.
    for (const auto &[option, filters] : optionFilters ())
      if (app.count (option) > 0 && std::find (filters.begin (), filters.end (), f.type) == filters.end ())
      {
        std::string list;
        for (const auto &x : filters)
          list += (list.empty () ? "" : ", ") + x;
        return option + " does nothing with --filter " + f.type + " (it is for " + list + ")";
      }
    for (const auto &w : lists.ratf_without)
    {
      if (w == "support") f.ratf_support = false;
      if (w == "persistence") f.ratf_persistence = false;
      if (w == "confirmation") f.ratf_confirmation = false;
      if (w == "free-space") f.ratf_free_space = false;
      if (w == "reach") f.ratf_reach = false;
      if (w == "map-support") f.ratf_map_support = false;
      if (w == "map-shape") f.ratf_map_shape = false;
      if (w == "weak") f.ratf_weak = false;
      if (w == "ring-support") f.ratf_ring_support = false;
      if (w == "gap-support") f.ratf_gap_support = false;
      if (w == "track-support") f.ratf_track_support = false;
      if (w == "mount-support") f.ratf_mount_support = false;
      if (w == "shadow-support") f.ratf_shadow_support = false;
    }
    for (const auto &w : lists.ratf_with)
    {
      if (std::find (lists.ratf_without.begin (), lists.ratf_without.end (), w) != lists.ratf_without.end ())
        return "--ratf-with: " + w + " is also in --ratf-without";
      if (w == "free-space") f.ratf_free_space = true;
    }
    return "";
  }
}
