#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <arcfilter/filters/filter_factory.h>
#include <arcfilter/filters/sensor_geometry.h>
#include <arcfilter/pipeline/registration_check.h>
#include <arcfilter/pipeline/stage_timer.h>

namespace arcfilter
{
  /** \brief What a run over a sequence did: how it ended, what it ran with, what it read, its
    * counts and Table IV timings. */
  struct RunMetrics
  {
    std::string status = "ok";           ///< ok, interrupted or failed
    std::string error;                   ///< with status failed: the error's one line
    std::string tool;                    ///< the program, e.g. "pcd_filter"
    /** \brief One option of the tool as the run had it. */
    struct Option
    {
      std::string name;                 ///< "--radius"
      std::vector<std::string> values;  ///< as given, or the default; empty for a flag
      enum class Kind { Value, List, Flag } kind = Kind::Value;
      bool set = false;                 ///< a flag: given
    };
    /// Every option of the tool as the run had it, defaults included: in JSON a value is a
    /// string, a list an array, a flag true or false.
    std::vector<Option> options;
    std::vector<std::string> inputs;     ///< the scans, in the order read
    std::vector<std::string> input_arguments;  ///< the inputs as the command line named them (absolute)
    std::string input_summary;           ///< what an input that is not PCD files held (a capture's sensor, rotations, what was dropped)
    std::uint64_t scans = 0;             ///< scans processed
    std::uint64_t scans_skipped = 0;     ///< bad files skipped (on-error skip)
    std::uint64_t empty_scans = 0;       ///< scans with no finite point
    std::uint64_t points_in = 0;         ///< points read
    std::uint64_t points_non_finite = 0; ///< NaN/Inf points (skipped, never kept)
    std::uint64_t points_kept = 0;
    std::uint64_t points_removed = 0;    ///< points_in - points_kept
    std::uint64_t occupied_voxels = 0;   ///< occupied map voxels at r_octree at the end
    std::uint64_t points_out_of_map_range = 0;
    bool interrupted = false;            ///< stopped early by a signal
    double wall_s = 0.0;                 ///< whole run, including file I/O
    std::uint64_t map_memory_bytes = 0;  ///< the OctoMap's own estimate (OcTree::memoryUsage) at the end
    std::uint64_t peak_rss_kb = 0;       ///< the process's peak resident set size at the end
    double io_ms_mean = 0.0;             ///< per scan: reading and writing files
    StageTimer timer;
    FilterConfig filter;                 ///< as run: independent_scans set when the check below turned the memory off
    SensorGeometry geometry;             ///< measured from scan geometry_scan, when the filter needs it
    std::size_t geometry_scan = 0;
    std::string geometry_use;            ///< how the filter used it; empty: not measured
    /// The sensor's sampling as it changed during the run: each later epoch's first scan, what
    /// was measured there and the step and spacing the filter took from it.
    struct GeometryEpoch
    {
      std::size_t scan = 0;
      SensorGeometry geometry;
      double azimuth_resolution_deg = 0.0, ring_spacing_deg = 0.0;
      bool rings = true;
    };
    std::vector<GeometryEpoch> geometry_epochs;
    std::size_t geometry_checks = 0;     ///< measurements after the first, to see whether it still fits
    double geometry_ms = 0.0;            ///< all measurements of the sampling, ms
    RegistrationCheck registration;      ///< whether the poses register the scans, for a filter with memory
    double octree_resolution = 1.0;
    /// The local frame's origin in the world frame: the map holds world - origin (see localOrigin()).
    double origin[3] = {0.0, 0.0, 0.0};

    /** \brief The metrics as a JSON document. */
    std::string toJson () const;
  };
}
