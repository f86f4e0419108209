#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include <arcfilter/filters/filter_factory.h>
#include <arcfilter/pipeline/run_metrics.h>
#include <arcfilter/io/sequence_reader.h>

namespace arcfilter
{
  /** \brief Everything a run over a sequence needs besides the input. */
  struct PipelineConfig
  {
    FilterConfig filter;
    bool world_frame = false;            ///< points already in the world frame
    double octree_resolution = 1.0;      ///< r_octree, m
    bool raycast = false;
    double max_range = -1.0;             ///< m, <= 0: unlimited
    double prob_hit = 0.7, prob_miss = 0.4;
    double clamp_min = 0.1192, clamp_max = 0.971;
    std::string output_dir;              ///< filtered PCDs; empty: none
    std::string map_path;                ///< .bt / .ot; empty: none
    std::size_t map_every = 0;           ///< also write the map every N scans; 0: at the end only
    bool skip_bad_files = false;         ///< go on after a bad file instead of stopping
    /// The local frame's origin (filters and map work in world - origin); unset: localOrigin() of
    /// the first scan that reads. With a map, it is also written to map_path + ".origin".
    std::optional<Eigen::Vector3d> origin;
    const std::atomic<bool> *stop = nullptr; ///< set from a signal handler to stop after the current scan
    /// Each scan's kept points, in scan order, after its filtered PCD is written (another sink,
    /// such as an output bag; its time counts as writing). Throwing stops the run.
    std::function<void (const Scan &, const pcl::Indices &)> on_kept;
  };

  class OctoMapBatchSink;
  struct SensorGeometry;

  /** \brief Whether the filter of \a filter reads a sensor geometry that was not given (ratf: the
    * azimuth step, ring spacing and spin axis; DROR: the azimuth step). */
  bool needsSensorGeometry (const FilterConfig &filter);

  /** \brief Measure the sensor's sampling from \a first (measureSensorGeometry(), into \a measured)
    * and set in \a filter what the user did not give: the steps and, tilted by half a degree or
    * more, the spin axis; for a pattern without rings, the spacing between returns as the azimuth
    * step and ratf's ring rules off. \a points_in_world and \a origin as for toWorldFrame().
    * Returns how it was used, for the metrics ("measured", "defaults: too few returns ...", ...).
    */
  std::string applySensorGeometry (const Scan &first, bool points_in_world, const Eigen::Vector3d &origin,
                                   FilterConfig &filter, SensorGeometry &measured);

  /** \brief After the first measurement of a run's sampling (applySensorGeometry()), whether it
    * still fits: looked at again every 300 scans, and sooner when a scan's return count is 1.5
    * times the last measured scan's or under 2/3 of it, never within 20 scans of the last look;
    * a quick measurement first, the whole one when that no longer fits. Decided by the scans
    * alone, so a rerun decides the same. See docs/filters.md, "Measured again". */
  class SamplingWatch
  {
    public:
      /** \brief \a user: the filter options as given; \a first: measured at scan \a scan, of
        * \a returns finite returns. */
      SamplingWatch (const FilterConfig &user, const SensorGeometry &first, std::size_t scan, std::size_t returns);
      /** \brief Look at scan \a index (\a world: in the local frame with its sensor pose, \a returns
        * finite) if due. True when the sampling changed: \a next holds the user's options with
        * the new geometry (takeSensorGeometry() copies it), \a measured what was measured. */
      bool look (std::size_t index, const pcl::PointCloud<PointXYZIL> &world, std::size_t returns, FilterConfig &next,
                 SensorGeometry &measured);
      /** \brief The line that says what changed, at \a file, after a look that returned true. */
      std::string message (const std::filesystem::path &file, const FilterConfig &used) const;
      std::size_t looks () const { return looks_; }
      double ms () const { return ms_; }   ///< time of all looks

    private:
      FilterConfig user_;
      SensorGeometry current_, previous_;
      std::size_t at_, returns_;
      std::size_t looks_ = 0;
      double ms_ = 0.0;
  };

  /** \brief Copy what applySensorGeometry() sets (steps, axis, rings, ring gaps, ring rules) from
    * \a from into \a to. */
  void takeSensorGeometry (FilterConfig &to, const FilterConfig &from);

  /** \brief The map sink of a run with \a config (resolution, probabilities, clamping, rays). */
  std::unique_ptr<OctoMapBatchSink> makeMapSink (const PipelineConfig &config);

  /** \brief The points of \a world (scan \a scan in the local frame) that \a filter keeps, into
    * \a kept; a null filter keeps every finite point. \a prepared: ratf's per-scan structures
    * made ahead (RangeAwareTemporalFilter::prepare), or null.
    */
  void filterCloud (pcl::FilterIndices<PointXYZIL> *filter, const Scan &scan,
                    const pcl::PointCloud<PointXYZIL>::Ptr &world, pcl::Indices &kept,
                    const std::shared_ptr<const void> &prepared = nullptr);

  /** \brief Progress after each scan: scans done (incl. skipped), total. */
  using ProgressFn = std::function<void (std::size_t done, std::size_t total)>;
  /** \brief One processed scan: its sequence position, file (as listed), points in, kept, and Table IV stage
    * times in ms (indexed by Stage). In batch mode "kept" is known only at release: -1 before. */
  using ScanReportFn = std::function<void (std::size_t index, const std::string &file, std::size_t points,
                                           long long kept, const double *stage_ms)>;
  /** \brief A non-fatal problem (a skipped file), one line. */
  using WarnFn = std::function<void (const std::string &message)>;

  /** \brief read -> world frame -> filter -> filtered PCDs + OctoMapBatchSink -> metrics.
    *
    * Streaming (default): each scan is judged as it arrives and the map is updated every M
    * scans. Batch (filter.batch, TPRF only changes): the paper's schedule, scans judged M at a
    * time. Memory is bounded by the buffer and the map, not by the number of scans.
    *
    * On a fatal input error the map and metrics of the scans processed so far are still
    * produced (\a metrics is filled in), then the error is rethrown.
    */
  void runPipeline (const PipelineConfig &config, SequenceReader &reader, RunMetrics &metrics,
                    const ProgressFn &progress = nullptr, const WarnFn &warn = nullptr,
                    const ScanReportFn &report = nullptr);
}
