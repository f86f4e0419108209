#pragma once

#include <string>
#include <utility>
#include <vector>

#include <pcl/filters/filter_indices.h>

#include <arcfilter/point_types.h>

namespace arcfilter
{
  /** \brief Which filter and its parameters, as the command line names them. */
  struct FilterConfig
  {
    std::string type = "ratf";          ///< see filterTypes()
    double radius = 1.5;                ///< r, m
    int k = 2;                          ///< K
    double beta = -1.0;                 ///< m; < 0: 0.15 r
    double p_floor = 0.02;
    std::size_t buffer_scans = 2;       ///< M
    bool independent_scans = false;     ///< judge each scan on its own (ratf, tprf): no memory of earlier scans
    /// Trust constant poses (ratf, tprf): without it, runPipeline() turns the memory off for a
    /// sequence whose poses never change while its scenes move (see checkRegistration()).
    bool registered = false;
    bool batch = false;                 ///< TPRF batch schedule
    float intensity_threshold = 10.f;   ///< LIOR
    bool lior_range_threshold = false;  ///< LIOR range-dependent threshold
    unsigned threads = 1;               ///< worker threads of the filters that have them (0: all cores)
    double scan_rate = 10.0;            ///< f_scan, Hz: ratf's spans in seconds become scans with it
    // Sensor geometry (DROR's alpha; the range-aware temporal filter's beam model). VLP-16 defaults.
    double azimuth_resolution_deg = 0.2;   ///< horizontal angular step between firings, deg
    double elevation_step_deg = 2.0;       ///< angle between neighbouring rings, deg
    /// The two above are the user's: else runPipeline() measures them from the first scan
    /// (measureSensorGeometry()), keeping these VLP-16 values when it cannot.
    bool azimuth_given = false, ring_spacing_given = false;
    /// ratf: the sensor's spin axis in its own frame (the rings are cones about it).
    double spin_axis[3] = {0.0, 0.0, 1.0};
    /// ratf: whether the returns lie on rings; false (a pattern without them) gives R9's ring-free
    /// form, and R4 and R8 do not act.
    bool rings = true;
    /// ratf R8: the ring gap by elevation, deg ((elevation, gap) ascending; empty: the ring
    /// spacing above at every elevation).
    std::vector<std::pair<double, double> > ring_gaps_deg;
    // DROR (Charron et al. 2018), published parameters.
    double dror_multiplier = 3.0;          ///< beta_d
    double dror_min_radius = 0.04;         ///< SR_min, m
    int dror_min_neighbors = 3;            ///< k_min, the point itself included
    // DSOR (Kurup and Bos 2021), published parameters.
    int dsor_k = 5;                        ///< neighbourhood size, the point itself included
    double dsor_std_mul = 0.01;            ///< s
    double dsor_range_mul = 0.05;          ///< r_mul, 1/m
    // Range-aware temporal filter (ratf): rules R1-R11 of range_aware_temporal_filter.h.
    bool ratf_support = true;              ///< R1 range-aware in-scan support
    bool ratf_persistence = true;          ///< R2 keep points in confirmed voxels
    bool ratf_confirmation = true;         ///< R3 confirm voxels seen >= tau_persist apart
    bool ratf_free_space = false;          ///< R4 free-space veto from past range images (opt-in)
    double ratf_tau_persist = 0.5;         ///< s, longer than the arc lifetime
    double ratf_support_kappa = 3.0;       ///< R(rho) = max(R_min, kappa rho dA)
    double ratf_voxel = 1.0;               ///< m, confirmation map voxel
    bool ratf_reach = true;                ///< R5 keep returns beyond the arc reach
    bool ratf_map_support = true;          ///< R6 keep returns within a voxel of confirmed structure
    bool ratf_map_shape = true;            ///< R6 only across the thin axes of that structure's returns
    bool ratf_ring_support = true;         ///< R8 support from the neighbouring beams of the adjacent rings
    bool ratf_gap_support = true;          ///< R9 support across dropouts along the scan
    bool ratf_track_support = true;        ///< R10 a lone return that continues a track of lone returns
    bool ratf_mount_support = true;        ///< R11 a lone return where the sensor frame had one, the sensor having moved
    bool ratf_shadow_support = true;       ///< R12 a return in the shadow of confirmed structure
    double ratf_reach_m = 40.0;            ///< D_reach, m (paper Sec. III-B: 39.71 m)
    int ratf_k = 1;                        ///< R1 other points of the same scan needed within R(rho)
    bool ratf_weak = true;                 ///< R7 weak returns need K_w neighbours (intensity inputs only)
    double ratf_weak_intensity = 1.0;      ///< I_weak, sensor intensity units (white diffuse = 100)
    int ratf_weak_k = 3;                   ///< K_w
    double ratf_weak_reference_range = 0.0;  ///< m; > 0: raw intensity, I_weak (R_ref / rho)^2
  };

  /** \brief The filter types makeFilter() knows, for help text and validation. */
  const char *filterTypes ();

  /** \brief True when the filter reads the intensity field. */
  bool filterNeedsIntensity (const FilterConfig &config);

  /** \brief Build the configured filter for PointXYZIL clouds; "none" gives nullptr.
    * \throws std::invalid_argument for an unknown type or an invalid parameter.
    */
  pcl::FilterIndices<PointXYZIL>::Ptr makeFilter (const FilterConfig &config);

  /** \brief Give a filter makeFilter() built the sensor geometry of \a config (ratf: its Sensor
    * and the ring rules it enables; DROR: its azimuth step), keeping everything it has learnt.
    * Other filters read no geometry. \throws std::invalid_argument as makeFilter(). */
  void setSensorGeometry (pcl::FilterIndices<PointXYZIL> &filter, const FilterConfig &config);
}
