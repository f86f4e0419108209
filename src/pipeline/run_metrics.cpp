#include <arcfilter/pipeline/run_metrics.h>

#include <nlohmann/json.hpp>

namespace arcfilter
{
  std::string
  RunMetrics::toJson () const
  {
    nlohmann::ordered_json j;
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
    auto &f = j["filter"];
    f["type"] = filter.type;
    f["radius"] = filter.radius;
    f["k"] = filter.k;
    f["beta"] = filter.beta >= 0.0 ? filter.beta : 0.15 * filter.radius;
    f["p_floor"] = filter.p_floor;
    f["buffer_scans"] = filter.buffer_scans;
    f["batch"] = filter.batch;
    f["intensity_threshold"] = filter.intensity_threshold;
    j["octree_resolution"] = octree_resolution;
    auto &t = j["timing_ms"];
    for (std::size_t i = 0; i < static_cast<std::size_t> (Stage::Count); ++i)
    {
      const auto s = static_cast<Stage> (i);
      if (timer.applicable (s) && scans > 0)  // no scan, no time: null, not 0
        t[StageTimer::key (s)] = {{"mean", timer.mean (s)}, {"max", timer.max (s)}};
      else
        t[StageTimer::key (s)] = nullptr;
    }
    return j.dump (2) + "\n";
  }
}
