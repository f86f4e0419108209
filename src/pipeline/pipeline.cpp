#include <arcfilter/io/atomic_file.h>
#include <arcfilter/filters/dror.h>
#include <arcfilter/filters/dsor.h>
#include <arcfilter/filters/filter_factory.h>
#include <arcfilter/filters/impl/radius_count.hpp>
#include <arcfilter/filters/lior.h>
#include <arcfilter/map/octomap_batch_sink.h>
#include <arcfilter/map/octomap_io.h>
#include <arcfilter/io/pcd_sequence_writer.h>
#include <arcfilter/pipeline/pipeline.h>
#include <arcfilter/filters/range_aware_temporal_filter.h>
#include <arcfilter/filters/ror.h>
#include <arcfilter/filters/sensor_geometry.h>
#include <arcfilter/pipeline/registration_check.h>
#include <arcfilter/pipeline/run_metrics.h>
#include <arcfilter/io/scan_prefetcher.h>
#include <arcfilter/pipeline/stage_timer.h>
#include <arcfilter/filters/temporal_probabilistic_radius_filter.h>
#include "pipeline/ordered_executor.h"
#include "common/recycling_pool.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <optional>
#include <shared_mutex>
#include <sstream>
#include <stdexcept>
#include <sys/resource.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

namespace arcfilter
{
  namespace
  {
    // Scans in flight with threads: read ahead of the filter, and filtered ahead of their effects.
    constexpr std::size_t kReadAhead = 3, kEffectsAhead = 4;
  }

  namespace
  {
    using Clock = std::chrono::steady_clock;
    double
    msBetween (Clock::time_point a, Clock::time_point b)
    {
      return std::chrono::duration<double, std::milli> (b - a).count ();
    }

    // Scans back that a filter's decisions draw on: ratf's persistence span, TPRF's buffer; 0 for
    // a filter without memory.
    std::size_t
    memorySpan (const FilterConfig &c, pcl::FilterIndices<PointXYZIL> *filter)
    {
      if (c.independent_scans || c.buffer_scans <= 1)
        return 0;
      if (const auto *ratf = dynamic_cast<RangeAwareTemporalFilter<PointXYZIL> *> (filter))
        return ratf->persistenceScans ();
      if (dynamic_cast<TemporalProbabilisticRadiusFilter<PointXYZIL> *> (filter))
        return c.buffer_scans - 1;
      return 0;
    }

    std::string
    registrationWarning (const RegistrationCheck &r, const SequenceReader &reader, const std::string &filter)
    {
      char what[256];
      if (r.motion.across_m > r.tolerance_m)
        std::snprintf (what, sizeof what, "their scenes lie %.2f m apart (%s's memory tolerates %.2f m at their median range of %.0f m)",
                       r.motion.across_m, filter.c_str (), r.tolerance_m, r.motion.median_range_m);
      else
        std::snprintf (what, sizeof what, "they share only %.0f %% of their points", 100.0 * r.motion.overlap);
      const auto file = [&reader] (std::size_t i) { return reader.files ()[i].filename ().string (); };
      return file (r.first) + " and " + file (r.last) + " have the same pose but " + what +
             ": the sensor moved and the poses do not say so; " +
             (r.memory_off_from > 0 ? "from " + file (r.memory_off_from) + " on, " : std::string ()) +
             "each scan is judged on its own, as with --independent-scans "
             "(give the sensor's poses to keep the memory, or --registered if it did not move)";
    }
  }

  bool
  needsSensorGeometry (const FilterConfig &f)
  {
    return (f.type == "ratf" && !(f.azimuth_given && f.ring_spacing_given)) || (f.type == "dror" && !f.azimuth_given);
  }

  namespace
  {
    // A cloud in the local world frame, with its sensor pose, back in the sensor's frame.
    pcl::PointCloud<PointXYZIL>
    inSensorFrame (const pcl::PointCloud<PointXYZIL> &world)
    {
      pcl::PointCloud<PointXYZIL> sensor = world;
      const Eigen::Matrix3f to_sensor = world.sensor_orientation_.conjugate ().toRotationMatrix ();
      const Eigen::Vector3f o = world.sensor_origin_.head<3> ();
      for (auto &p : sensor)
        p.getVector3fMap () = to_sensor * (p.getVector3fMap () - o);
      return sensor;
    }

    std::string
    useSensorGeometry (const pcl::PointCloud<PointXYZIL> &sensor, FilterConfig &f, SensorGeometry &measured)
    {
      measured = measureSensorGeometry (sensor);
      if (!measured.measured)
        return "defaults: " + measured.why;
      if (measured.pattern != "rings")
      {
        // A pattern without rings (a rosette, a scattered band): the support radius scales with the
        // spacing between neighbouring returns, and the rules that walk rings (R8, R4) have none to
        // walk, unless the user gave a ring spacing.
        if (!f.azimuth_given)
          f.azimuth_resolution_deg = std::max (0.001, std::round (measured.spacing_deg * 1000.0) / 1000.0);
        if (f.type == "ratf" && !f.ring_spacing_given)
        {
          f.rings = false;
          f.ratf_ring_support = f.ratf_free_space = false;
        }
        return "measured: no rings (" + measured.why + "): the spacing between returns for the azimuth step" +
               (f.type == "ratf" && !f.ring_spacing_given ? ", ring rules off" : "");
      }
      // The estimates hold to about 1 %: kept to the digits that carry it, so that a sensor measured
      // at 0.2 deg is filtered exactly as one given 0.2.
      if (!f.azimuth_given)
        f.azimuth_resolution_deg = std::round (measured.azimuth_step_deg * 1000.0) / 1000.0;
      // R8 looks for the nearest ring above or below a return: its window takes the gap that 90 %
      // of returns have to their nearest ring, so that a sensor's sparse rings (a VLP-32C's top,
      // an HDL-64E's lower block) are bridged as its dense ones are.
      if (!f.ring_spacing_given && f.type == "ratf")
      {
        f.elevation_step_deg = std::round (measured.ring_spacing_p90_deg * 100.0) / 100.0;
        // Where the rings crowd or thin out, the window takes the gap at the return's own elevation.
        f.ring_gaps_deg.clear ();
        for (const auto &e : measured.ring_gaps_deg)
          f.ring_gaps_deg.emplace_back (e.first, std::round (e.second * 100.0) / 100.0);
      }
      // A tilt below half a degree moves the elevations of R8's neighbours (a few steps apart in
      // azimuth) by thousandths of a degree: the sensor's own z is kept.
      if (f.type == "ratf" && measured.tilt_deg >= 0.5)
        for (int k = 0; k < 3; ++k)
          f.spin_axis[k] = measured.spin_axis[k];
      return f.azimuth_given || f.ring_spacing_given ? "measured, where not given" : "measured";
    }
  }

  std::string
  applySensorGeometry (const Scan &first, bool points_in_world, const Eigen::Vector3d &origin, FilterConfig &f,
                       SensorGeometry &measured)
  {
    if (!points_in_world)
      return useSensorGeometry (*first.points, f, measured);
    // back into the sensor frame, from the local frame (georeferenced points)
    pcl::PointCloud<PointXYZIL> world;
    toWorldFrame (first, true, world, origin);
    return useSensorGeometry (inSensorFrame (world), f, measured);
  }

  namespace
  {
    // How often the sampling is looked at again: every kEvery scans, and sooner when a scan's
    // return count moves by kCountRatio from the last measured one's (a spin rate twice as fast
    // halves the returns of a rotation), but never within kMinGap scans of the last look.
    constexpr std::size_t kEvery = 300, kMinGap = 20;
    constexpr double kCountRatio = 1.5;

    // A sampling that no longer fits: the pattern changed, or (rings) the azimuth step by more
    // than the 1 % the estimate holds to and the few per cent a spin rate wanders (5 %), or the
    // spin axis by a degree, or (no rings) the spacing twofold: the spacing between returns of a
    // pattern without rings follows how much of its field returns (sky, ground), 1.5-fold within
    // one simulated Mid-360 flight.
    bool
    samplingChanged (const SensorGeometry &was, const SensorGeometry &now)
    {
      if (was.pattern != now.pattern)
        return true;
      if (now.pattern == "rings")
        return std::abs (now.azimuth_step_deg / was.azimuth_step_deg - 1.0) > 0.05 ||
               std::abs (now.spin_axis.dot (was.spin_axis)) < std::cos (M_PI / 180.0);
      return now.spacing_deg > 2.0 * was.spacing_deg || was.spacing_deg > 2.0 * now.spacing_deg;
    }

    std::string
    samplingMessage (const std::filesystem::path &file, const SensorGeometry &was, const SensorGeometry &now,
                     const FilterConfig &f)
    {
      auto describe = [] (const SensorGeometry &g) {
        char s[96];
        if (g.pattern == "rings")
          std::snprintf (s, sizeof s, "rings, azimuth step %.3g deg", g.azimuth_step_deg);
        else
          std::snprintf (s, sizeof s, "no rings, spacing %.3g deg", g.spacing_deg);
        return std::string (s);
      };
      char use[96];
      if (f.type == "ratf" && f.rings)
        std::snprintf (use, sizeof use, "azimuth step %g deg, ring spacing %g deg", f.azimuth_resolution_deg, f.elevation_step_deg);
      else
        std::snprintf (use, sizeof use, "azimuth step %g deg", f.azimuth_resolution_deg);
      return file.filename ().string () + ": the sensor's sampling changed (" + describe (now) + ", was " + describe (was) +
             "): filtering goes on with " + use;
    }
  }

  SamplingWatch::SamplingWatch (const FilterConfig &user, const SensorGeometry &first, std::size_t scan, std::size_t returns)
    : user_ (user), current_ (first), at_ (scan), returns_ (returns)
  {
  }

  bool
  SamplingWatch::look (std::size_t index, const pcl::PointCloud<PointXYZIL> &world, std::size_t returns, FilterConfig &next,
                       SensorGeometry &measured)
  {
    if (index < at_ + kMinGap)
      return false;
    const double ratio = static_cast<double> (returns + 1) / static_cast<double> (returns_ + 1);
    if (!(index >= at_ + kEvery || ratio > kCountRatio || ratio * kCountRatio < 1.0))
      return false;
    // A quick look first (a quarter of the samples, the steps along the rings only); the whole
    // measurement only when that no longer fits.
    const auto t0 = Clock::now ();
    const pcl::PointCloud<PointXYZIL> sensor = inSensorFrame (world);
    const SensorGeometry quick = measureSensorGeometry (sensor, true);
    next = user_;
    const bool changed = quick.measured && samplingChanged (current_, quick) &&
                         (useSensorGeometry (sensor, next, measured), measured.measured && samplingChanged (current_, measured));
    ms_ += msBetween (t0, Clock::now ());
    ++looks_;
    at_ = index;
    returns_ = returns;
    if (changed)
    {
      previous_ = current_;
      current_ = measured;
    }
    return changed;
  }

  std::string
  SamplingWatch::message (const std::filesystem::path &file, const FilterConfig &used) const
  {
    return samplingMessage (file, previous_, current_, used);
  }

  void
  takeSensorGeometry (FilterConfig &to, const FilterConfig &from)
  {
    to.azimuth_resolution_deg = from.azimuth_resolution_deg;
    to.elevation_step_deg = from.elevation_step_deg;
    std::copy (from.spin_axis, from.spin_axis + 3, to.spin_axis);
    to.rings = from.rings;
    to.ring_gaps_deg = from.ring_gaps_deg;
    to.ratf_ring_support = from.ratf_ring_support;
    to.ratf_free_space = from.ratf_free_space;
  }

  std::unique_ptr<OctoMapBatchSink>
  makeMapSink (const PipelineConfig &cfg)
  {
    auto sink = std::make_unique<OctoMapBatchSink> (cfg.octree_resolution, cfg.filter.buffer_scans);
    sink->setProbHitMiss (cfg.prob_hit, cfg.prob_miss);
    sink->setClampingThresholds (cfg.clamp_min, cfg.clamp_max);
    sink->setRaycast (cfg.raycast);
    sink->setMaxRange (cfg.max_range);
    return sink;
  }

  void
  filterCloud (pcl::FilterIndices<PointXYZIL> *filter, const Scan &scan,
               const pcl::PointCloud<PointXYZIL>::Ptr &world, pcl::Indices &kept,
               const std::shared_ptr<const void> &prepared)
  {
    if (!filter)
    {
      kept.clear ();
      for (std::size_t i = 0; i < world->size (); ++i)
      {
        const auto &p = (*world)[i];
        if (detail::isFinitePoint (p))
          kept.push_back (static_cast<pcl::index_t> (i));
      }
      return;
    }
    if (auto *ratf = dynamic_cast<RangeAwareTemporalFilter<PointXYZIL> *> (filter))
    {
      ratf->setIntensityValid (scan.has_intensity);  // else every intensity reads 0
      ratf->setPrepared (std::static_pointer_cast<const RangeAwareTemporalFilter<PointXYZIL>::Prepared> (prepared));
    }
    filter->setInputCloud (world);
    filter->filter (kept);
  }

  void
  runPipeline (const PipelineConfig &cfg, SequenceReader &reader, RunMetrics &m,
               const ProgressFn &progress, const WarnFn &warn, const ScanReportFn &report)
  {
    const auto t_run = Clock::now ();
    m = RunMetrics ();
    m.filter = cfg.filter;
    m.octree_resolution = cfg.octree_resolution;

    const bool prefetch = cfg.filter.threads > 1;

    // The first scan that reads (a bad one is reported when its turn comes): the local frame, the
    // sensor's sampling and the registration check start from it.
    Scan first;
    bool have_first = false;
    std::string bytes;
    for (std::size_t i = reader.position (); i < reader.size () && !have_first; ++i)
      try
      {
        reader.read (i, first, bytes);
        have_first = true;
      }
      catch (const InputError &)
      {
      }
    Eigen::Vector3d origin = Eigen::Vector3d::Zero ();
    if (cfg.origin)
      origin = *cfg.origin;
    else if (have_first)
    {
      origin = localOrigin (first, cfg.world_frame);
      // No LiDAR reaches 5 km: a pose that far from its own points (a zero VIEWPOINT on
      // georeferenced points) would make every range, and every range-aware rule, wrong.
      if (cfg.world_frame && warn)
      {
        pcl::PointCloud<PointXYZIL> local;
        toWorldFrame (first, true, local, origin);
        for (const auto &p : local)
          if (detail::isFinitePoint (p))
          {
            const double d = (p.getVector3fMap () - local.sensor_origin_.head<3> ()).cast<double> ().norm ();
            if (d > 5000.0)
            {
              char km[32];
              std::snprintf (km, sizeof km, "%.0f", d / 1000.0);
              warn (first.path.string () + ": its sensor pose is " + km + " km from its points (--frame world): ranges "
                    "are measured from the pose, so give the sensor's poses (VIEWPOINT or --poses)");
            }
            break;
          }
      }
    }
    for (int a = 0; a < 3; ++a)
      m.origin[a] = origin[a];

    // The sensor's sampling, where the user gave none: from the first scan with returns enough to
    // measure (a scanner looking down from its pad may see nothing at first), among the first 20.
    std::size_t geometry_returns = 0;  // finite returns of the scan last measured
    if (have_first && needsSensorGeometry (cfg.filter))
    {
      Scan later;
      const std::size_t end = std::min (reader.size (), first.index + 20);
      for (std::size_t j = first.index; j < end; ++j)
        try
        {
          if (j > first.index)
            reader.read (j, later, bytes);
          const Scan &scan = j > first.index ? later : first;
          FilterConfig measured = cfg.filter;
          const auto t0 = Clock::now ();
          m.geometry_use = applySensorGeometry (scan, cfg.world_frame, origin, measured, m.geometry);
          m.geometry_ms += msBetween (t0, Clock::now ());
          m.geometry_scan = scan.index;
          geometry_returns = scan.points->size () - scan.non_finite;
          if (m.geometry.measured || j + 1 == end)
          {
            m.filter = measured;
            break;
          }
        }
        catch (const InputError &)
        {
        }
    }

    // --threads N: one thread reads the next scan while this one is filtered (reading, parsing
    // and the world transform are about as costly as the filter), N - 1 search. Measured here
    // this beats giving both threads to the search, whose serial steps leave the second idle.
    FilterConfig filter_cfg = m.filter;
    if (prefetch)
      filter_cfg.threads -= 1;
    auto filter = makeFilter (filter_cfg);

    // A filter that remembers earlier scans needs them in one frame. Poses that never change while
    // the scene moves (identity poses from a moving vehicle) would have it match each scan against
    // structure that has since moved on: such scans are judged each on their own.
    const std::size_t span = memorySpan (m.filter, filter.get ());
    if (have_first && !cfg.filter.registered && span > 0)
    {
      auto *memory_ratf = dynamic_cast<RangeAwareTemporalFilter<PointXYZIL> *> (filter.get ());
      const double radius = cfg.filter.radius;
      m.registration = checkRegistration (reader, first, cfg.world_frame, origin, span, [memory_ratf, radius] (double rho) {
        return memory_ratf ? memory_ratf->supportRadius (rho) : radius;
      });
      if (m.registration.verdict == RegistrationCheck::Verdict::Unregistered)
      {
        filter_cfg.independent_scans = m.filter.independent_scans = true;
        filter = makeFilter (filter_cfg);
        if (warn)
          warn (registrationWarning (m.registration, reader, cfg.filter.type));
      }
    }
    auto *tprf = dynamic_cast<TemporalProbabilisticRadiusFilter<PointXYZIL> *> (filter.get ());
    const bool batch = tprf && cfg.filter.batch;
    auto *ratf = dynamic_cast<RangeAwareTemporalFilter<PointXYZIL> *> (filter.get ());
    if (!tprf)
    {
      m.timer.setApplicable (Stage::BufferConstruction, false);
      m.timer.setApplicable (Stage::BufferUpdate, false);
    }
    if (!filter)
      m.timer.setApplicable (Stage::NeighbourSearch, false);
    // Scans that stay in place at the start (a drone on its pad) may move later, the poses still
    // unchanged: while they are, ratf measures again at scans 2P, 4P, ... and then every 100 scans
    // (P its span), against the scan P before, and turns its memory off for good once they move.
    bool watching = ratf && m.registration.verdict == RegistrationCheck::Verdict::Registered;
    // The sensor's sampling may change during a run (another spin rate, another sensor in a list
    // of inputs).
    std::optional<SamplingWatch> watch;
    if (needsSensorGeometry (cfg.filter) && m.geometry.measured)
      watch.emplace (cfg.filter, m.geometry, m.geometry_scan, geometry_returns);
    std::deque<std::pair<std::size_t, pcl::PointCloud<PointXYZIL>::ConstPtr> > recent;
    std::size_t next_check = 2 * span;

    const auto sink_ptr = makeMapSink (cfg);
    OctoMapBatchSink &sink = *sink_ptr;
    std::unique_ptr<PcdSequenceWriter> writer;
    if (!cfg.output_dir.empty ())
      writer.reset (new PcdSequenceWriter (cfg.output_dir));

    // Batch mode holds the scans of the open batch until the filter releases them.
    std::deque<std::shared_ptr<const Scan> > held;
    std::deque<pcl::PointCloud<PointXYZIL>::Ptr> held_world;
    double io_ms = 0.0;        // waiting for input, on the reading side
    double io_write_ms = 0.0;  // writing outputs, on the side that applies a scan's effects
    const bool needs_intensity = filterNeedsIntensity (cfg.filter);

    auto emit = [&] (const Scan &scan, const pcl::PointCloud<PointXYZIL> &world, const pcl::Indices &kept) {
      m.points_kept += kept.size ();
      if (writer)
      {
        const auto t0 = Clock::now ();
        writer->write (scan, kept);
        io_write_ms += msBetween (t0, Clock::now ());
      }
      if (cfg.on_kept)
      {
        const auto t0 = Clock::now ();
        cfg.on_kept (scan, kept);
        io_write_ms += msBetween (t0, Clock::now ());
      }
      const auto t1 = Clock::now ();
      const bool flushed = sink.addScan (world, kept, world.sensor_origin_.head<3> ());
      const double add_ms = msBetween (t1, Clock::now ());
      if (flushed)
      {
        const auto &ft = sink.lastFlushTimes ();
        m.timer.add (Stage::GlobalMapUpdate, ft.update_ms);
        m.timer.add (Stage::TotalMapUpdate, add_ms);
        m.timer.add (Stage::TotalIteration, add_ms);
      }
      else
      {
        m.timer.add (Stage::TotalMapUpdate, add_ms);
        m.timer.add (Stage::TotalIteration, add_ms);
      }
    };

    auto finish = [&] () {
      if (batch && tprf->flushBatch ())
      {
        const auto &rel = tprf->getReleasedIndices ();
        for (std::size_t j = 0; j < rel.size () && j < held.size (); ++j)
          emit (*held[j], *held_world[j], rel[j]);
        m.timer.endScan ();
      }
      sink.flush ();
      m.points_removed = m.points_in - m.points_kept;
      if (watch)
      {
        m.geometry_checks = watch->looks ();
        m.geometry_ms += watch->ms ();
      }
      m.points_out_of_map_range = sink.outOfRange ();
      m.occupied_voxels = sink.countOccupiedVoxels ();
      m.map_memory_bytes = sink.tree ().memoryUsage ();
      struct rusage ru;
      if (::getrusage (RUSAGE_SELF, &ru) == 0)
        m.peak_rss_kb = static_cast<std::uint64_t> (ru.ru_maxrss);
      if (!cfg.map_path.empty ())
      {
        const auto t0 = Clock::now ();
        sink.write (cfg.map_path);
        io_write_ms += msBetween (t0, Clock::now ());
      }
      m.io_ms_mean = m.scans ? (io_ms + io_write_ms) / static_cast<double> (m.scans) : 0.0;
      m.wall_s = std::chrono::duration<double> (Clock::now () - t_run).count ();
    };

    // A scan's kept indices travel with its effects; pooled, a KITTI scan's 0.5 MB is not
    // allocated per scan on one thread and freed on the other.
    auto kept_pool = detail::RecyclingPool<pcl::Indices>::create ();
    std::string last_fields;
    const std::size_t total = reader.size ();
    // With threads, what ratf derives from a scan alone (half its time) is made off the filtering
    // thread when possible (with N = 2 when the other thread has nothing else to do), so that the
    // filtering thread, the pipeline's serial path, does only the rest.
    // prepare() reads the filter's settings: a new sensor geometry is set while none runs.
    std::shared_mutex settings;
    ScanPrefetcher::Prepare prepare;
    if (prefetch && ratf)
      prepare = [ratf, &settings, pool = detail::RecyclingPool<RangeAwareTemporalFilter<PointXYZIL>::Prepared>::create ()] (
                  const pcl::PointCloud<PointXYZIL> &world) {
        auto p = pool->take ();
        std::shared_lock<std::shared_mutex> lock (settings);
        ratf->prepare (world, *p);
        return std::shared_ptr<const void> (std::move (p));
      };
    // With N = 2, one thread filters and the other both reads ahead (kReadAhead scans) and applies
    // the filtered scans' effects: three threads on two cores measured 20-25 % idle, because the
    // scheduler kept each thread on its core and the two that shared one had the most work. With
    // N > 2, N - 1 threads read (several scans at once) and one applies the effects.
    const bool driven = prefetch && cfg.filter.threads == 2;
    if (!cfg.map_path.empty ())
      writeMapOrigin (cfg.map_path, origin);
    ScanPrefetcher source (reader, cfg.world_frame, cfg.skip_bad_files, prefetch, kReadAhead, std::move (prepare),
                           driven ? 0u : std::max (1u, cfg.filter.threads - 1), origin);
    // Everything a filtered scan changes (files, map, metrics, reports) is posted in scan order;
    // with threads it happens while the next scan is filtered, exactly as it would inline.
    detail::OrderedExecutor effects (prefetch, kEffectsAhead);
    if (driven)
    {
      // Two scans read ahead keep the filtering thread fed; effects next, so that their buffers
      // come back soon (a KITTI scan in flight is about 10 MB, and each new one page faults);
      // then reading further ahead and preparing.
      effects.setIdleWork ([&source] { return source.readAhead (2); }, [&source] { return source.readAhead (); });
      source.setOnRoom ([&effects] { effects.poke (); });
    }
    try
    {
      while (true)
      {
        if (cfg.stop && cfg.stop->load ())
        {
          m.interrupted = true;
          break;
        }
        const auto t_read = Clock::now ();
        auto item = source.next ();
        if (item.kind == ScanPrefetcher::Item::Kind::End)
          break;
        if (item.kind == ScanPrefetcher::Item::Kind::Bad)
        {
          try
          {
            std::rethrow_exception (item.error);
          }
          catch (const InputError &e)
          {
            if (!cfg.skip_bad_files)
              throw;
            effects.post ([&, message = std::string (e.what ()) + " (skipped)", position = item.position] {
              if (warn)
                warn (message);
              ++m.scans_skipped;
              if (progress)
                progress (position, total);
            });
            continue;
          }
        }
        auto scan = std::make_shared<Scan> (std::move (item.scan));
        if (needs_intensity && !scan->has_intensity)
          throw InputError (scan->path, "the " + cfg.filter.type + " filter needs an 'intensity' field, and this file has none");
        {
          std::string fields;
          for (const auto &f : scan->blob->fields)
            fields += (fields.empty () ? "" : " ") + f.name;
          if (!last_fields.empty () && fields != last_fields && warn)
            effects.post ([&, message = scan->path.string () + ": fields change from '" + last_fields + "' to '" +
                                        fields + "'; each output keeps its own file's fields"] { warn (message); });
          last_fields = fields;
        }
        io_ms += msBetween (t_read, Clock::now ());

        const auto world = item.world;
        if (watching)
        {
          watching = samePose (first.pose, scan->pose);
          recent.emplace_back (scan->index, world);
          if (recent.size () > span + 1)
            recent.pop_front ();
          if (watching && scan->index >= next_check && recent.front ().first + span == scan->index)
          {
            RegistrationCheck &r = m.registration;
            const Misregistration motion = measureMisregistration (*recent.front ().second, *world);
            const double tolerance = ratf->supportRadius (motion.median_range_m);
            ++r.checks;
            if (judgeMotion (motion, tolerance) == RegistrationCheck::Verdict::Unregistered)
            {
              r.verdict = RegistrationCheck::Verdict::Unregistered;
              r.first = recent.front ().first;
              r.last = scan->index;
              r.motion = motion;
              r.tolerance_m = tolerance;
              r.memory_off_from = scan->index;
              ratf->setTemporalMemory (false);
              m.filter.independent_scans = true;
              watching = false;
              if (warn)
                effects.post ([&, message = registrationWarning (r, reader, cfg.filter.type)] { warn (message); });
            }
            next_check = scan->index + std::min<std::size_t> (scan->index, 100);
          }
          if (!watching)
            recent.clear ();
        }
        if (watch)
        {
          FilterConfig next;
          SensorGeometry g;
          if (watch->look (scan->index, *world, world->size () - scan->non_finite, next, g))
          {
            // The metrics' filter block stays the first epoch's; the epochs list the later ones.
            takeSensorGeometry (filter_cfg, next);
            {
              std::unique_lock<std::shared_mutex> lock (settings);
              setSensorGeometry (*filter, filter_cfg);
            }
            m.geometry_epochs.push_back ({scan->index, g, next.azimuth_resolution_deg, next.elevation_step_deg, next.rings});
            if (warn)
              effects.post ([&, message = watch->message (scan->path, next)] { warn (message); });
          }
        }
        const std::shared_ptr<pcl::Indices> kept_ptr = kept_pool->take ();
        pcl::Indices &kept = *kept_ptr;
        const auto t_filter = Clock::now ();
        filterCloud (filter.get (), *scan, world, kept, item.prepared);
        const double filter_ms = msBetween (t_filter, Clock::now ());
        TemporalProbabilisticRadiusFilter<PointXYZIL>::Timings tprf_ms;
        if (tprf)
          tprf_ms = tprf->getLastTimings ();

        // What this scan releases: itself (streaming) or, in batch mode, the held batch.
        std::vector<std::shared_ptr<const Scan> > out_scans;
        std::vector<pcl::PointCloud<PointXYZIL>::Ptr> out_worlds;
        std::vector<std::shared_ptr<const pcl::Indices> > out_kept;
        if (batch)
        {
          held.push_back (scan);
          held_world.push_back (world);
          if (tprf->isReleased ())
          {
            const auto &rel = tprf->getReleasedIndices ();
            for (std::size_t j = 0; j < rel.size (); ++j)
            {
              out_scans.push_back (held[j]);
              out_worlds.push_back (held_world[j]);
              out_kept.push_back (std::make_shared<const pcl::Indices> (rel[j]));
            }
            held.clear ();
            held_world.clear ();
          }
        }
        else
        {
          out_scans.push_back (scan);
          out_worlds.push_back (world);
          out_kept.push_back (kept_ptr);
        }

        effects.post ([&, scan, world, filter_ms, tprf_ms, position = item.position, out_scans = std::move (out_scans),
                       out_worlds = std::move (out_worlds), out_kept = std::move (out_kept)] {
          m.points_in += world->size ();
          m.points_non_finite += scan->non_finite;
          if (world->size () == scan->non_finite)
            ++m.empty_scans;
          if (tprf)
          {
            m.timer.add (Stage::BufferUpdate, tprf_ms.buffer_update_ms);
            m.timer.add (Stage::BufferConstruction, tprf_ms.buffer_construction_ms);
            m.timer.add (Stage::NeighbourSearch, tprf_ms.search_ms);
          }
          else if (filter)
            m.timer.add (Stage::NeighbourSearch, filter_ms);
          m.timer.add (Stage::TotalIteration, filter_ms);
          for (std::size_t j = 0; j < out_scans.size (); ++j)
            emit (*out_scans[j], *out_worlds[j], *out_kept[j]);
          if (report)
            report (m.scans, scan->path.string (), world->size (),
                    batch ? -1 : static_cast<long long> (out_kept.front ()->size ()), m.timer.current ());
          m.timer.endScan ();
          ++m.scans;
          if (cfg.map_every > 0 && m.scans % cfg.map_every == 0 && !cfg.map_path.empty ())
          {
            const auto t0 = Clock::now ();
            sink.write (cfg.map_path);
            io_write_ms += msBetween (t0, Clock::now ());
          }
          if (progress)
            progress (position, total);
        });
      }
      effects.drain ();
    }
    catch (...)
    {
      // What was processed before the failure still gets a valid map and metrics. A scan's
      // effects that failed before this error came first: that is the error to report.
      std::exception_ptr error = std::current_exception ();
      try
      {
        effects.drain ();
      }
      catch (...)
      {
        error = std::current_exception ();
      }
      try
      {
        finish ();
      }
      catch (...)
      {
      }
      std::rethrow_exception (error);
    }
    finish ();
  }
}
