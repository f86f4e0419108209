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
