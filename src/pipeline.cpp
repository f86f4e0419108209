#include <arcfilter/atomic_file.h>
#include <arcfilter/dror.h>
#include <arcfilter/dsor.h>
#include <arcfilter/filter_factory.h>
#include <arcfilter/lior.h>
#include <arcfilter/octomap_batch_sink.h>
#include <arcfilter/pcd_sequence_writer.h>
#include <arcfilter/pipeline.h>
#include <arcfilter/range_aware_temporal_filter.h>
#include <arcfilter/ror.h>
#include <arcfilter/run_metrics.h>
#include <arcfilter/scan_prefetcher.h>
#include <arcfilter/stage_timer.h>
#include <arcfilter/temporal_probabilistic_radius_filter.h>
#include "ordered_executor.h"
#include "recycling_pool.h"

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

  // ---------------------------------------------------------------- StageTimer

  void StageTimer::add (Stage stage, double ms) { current_[idx (stage)] += ms; }

  void
  StageTimer::endScan ()
  {
    for (std::size_t i = 0; i < N; ++i)
    {
      sum_[i] += current_[i];
      max_[i] = std::max (max_[i], current_[i]);
      current_[i] = 0.0;
    }
    ++scans_;
  }

  void StageTimer::setApplicable (Stage stage, bool applicable) { applicable_[idx (stage)] = applicable; }

  double StageTimer::mean (Stage stage) const { return scans_ ? sum_[idx (stage)] / scans_ : 0.0; }

  const char *
  StageTimer::name (Stage stage)
  {
    static const char *names[] = {"Transient Buffer Construction", "Transient Buffer Update",
                                  "Radius Neighbor Search", "Global Map Update", "Total Map Update",
                                  "Total Iteration"};
    return names[idx (stage)];
  }

  const char *
  StageTimer::key (Stage stage)
  {
    static const char *keys[] = {"transient_buffer_construction", "transient_buffer_update",
                                 "radius_neighbor_search", "global_map_update", "total_map_update",
                                 "total_iteration"};
    return keys[idx (stage)];
  }

  std::string
  StageTimer::table () const
  {
    std::ostringstream o;
    char line[160];
    std::snprintf (line, sizeof line, "%-31s %12s %12s\n", "Stage (per scan)", "mean (ms)", "max (ms)");
    o << line;
    for (std::size_t i = 0; i < N; ++i)
    {
      const auto s = static_cast<Stage> (i);
      if (applicable (s))
        std::snprintf (line, sizeof line, "%-31s %12.3f %12.3f\n", name (s), mean (s), max (s));
      else
        std::snprintf (line, sizeof line, "%-31s %12s %12s\n", name (s), "N/A", "N/A");
      o << line;
    }
    return o.str ();
  }

  // ---------------------------------------------------------------- filters

  const char *filterTypes () { return "ratf|tprf|lior|ror|dror|dsor|none"; }

  bool filterNeedsIntensity (const FilterConfig &c) { return c.type == "lior"; }

  pcl::FilterIndices<PointXYZIL>::Ptr
  makeFilter (const FilterConfig &c)
  {
    if (!(c.radius > 0.0) || !std::isfinite (c.radius))
      throw std::invalid_argument ("--radius must be > 0 m");
    if (c.k < 1)
      throw std::invalid_argument ("--k must be >= 1");
    if (c.buffer_scans < 1)
      throw std::invalid_argument ("--buffer-scans must be >= 1");
    if (c.type == "none")
      return nullptr;
    if (c.type == "ror")
    {
      auto f = std::make_shared<ROR<PointXYZIL> > ();
      f->setRadiusSearch (c.radius);
      f->setMinNeighborsInRadius (c.k);
      f->setNumberOfThreads (c.threads);
      return f;
    }
    if (c.type == "lior")
    {
      auto f = std::make_shared<LIOR<PointXYZIL> > ();
      f->setRadiusSearch (c.radius);
      f->setMinNeighborsInRadius (c.k);
      f->setIntensityThreshold (c.intensity_threshold);
      f->setRangeDependentThreshold (c.lior_range_threshold);
      return f;
    }
    if (c.type == "dror")
    {
      if (!(c.azimuth_resolution_deg > 0.0))
        throw std::invalid_argument ("--azimuth-resolution must be > 0 deg");
      auto f = std::make_shared<DROR<PointXYZIL> > ();
      f->setAzimuthResolution (c.azimuth_resolution_deg * M_PI / 180.0);
      f->setRadiusMultiplier (c.dror_multiplier);
      f->setMinSearchRadius (c.dror_min_radius);
      f->setMinNeighbors (c.dror_min_neighbors);
      return f;
    }
    if (c.type == "ratf")
    {
      if (!(c.azimuth_resolution_deg > 0.0) || !(c.elevation_step_deg > 0.0))
        throw std::invalid_argument ("--azimuth-resolution and --ring-spacing must be > 0 deg");
      auto f = std::make_shared<RangeAwareTemporalFilter<PointXYZIL> > ();
      RangeAwareTemporalFilter<PointXYZIL>::Sensor s;
      s.azimuth_step = c.azimuth_resolution_deg * M_PI / 180.0;
      s.elevation_step = c.elevation_step_deg * M_PI / 180.0;
      f->setSensor (s);
      f->setSupport (c.ratf_support, c.ratf_support_kappa, 0.1, c.ratf_k);
      f->setArcReach (c.ratf_reach, c.ratf_reach_m);
      f->setPersistence (c.ratf_persistence);
      f->setConfirmation (c.ratf_confirmation, c.ratf_tau_persist);
      f->setFreeSpace (c.ratf_free_space);
      f->setMapSupport (c.ratf_map_support);
      f->setMapSupportShape (c.ratf_map_shape);
      f->setRingSupport (c.ratf_ring_support);
      f->setGapSupport (c.ratf_gap_support);
      f->setTrackSupport (c.ratf_track_support);
      f->setVoxelSize (c.ratf_voxel);
      if (c.ratf_weak_k < 1)
        throw std::invalid_argument ("--ratf-weak-k must be >= 1");
      f->setWeakReturns (c.ratf_weak, static_cast<float> (c.ratf_weak_intensity), c.ratf_weak_k,
                         c.ratf_weak_reference_range);
      return f;
    }
    if (c.type == "dsor")
    {
      auto f = std::make_shared<DSOR<PointXYZIL> > ();
      f->setMeanK (c.dsor_k);
      f->setStddevMulThresh (c.dsor_std_mul);
      f->setRangeMultiplier (c.dsor_range_mul);
      return f;
    }
    if (c.type == "tprf")
    {
      auto f = std::make_shared<TemporalProbabilisticRadiusFilter<PointXYZIL> > ();
      f->setRadiusSearch (c.radius);
      f->setMinNeighborsInRadius (c.k);
      if (c.beta >= 0.0)
        f->setBeta (c.beta);
      f->setProbabilityFloor (c.p_floor);
      f->setBufferScans (c.buffer_scans);
      f->setBatchMode (c.batch);
      f->setNumberOfThreads (c.threads);
      return f;
    }
    throw std::invalid_argument ("unknown filter '" + c.type + "' (expected " + filterTypes () + ")");
  }

  // ---------------------------------------------------------------- files

  void
  writeTextFileAtomic (const std::string &path, const std::string &text)
  {
    namespace fs = std::filesystem;
    const fs::path target (path);
    fs::path dir = target.parent_path ();
    if (dir.empty ())
      dir = ".";
    std::error_code ec;
    if (fs::is_directory (target, ec))
      throw std::runtime_error (path + ": is a directory");
    const fs::path tmp = dir / ("." + target.filename ().string () + ".tmp-" + std::to_string (::getpid ()));
    bool ok;
    {
      std::ofstream f (tmp, std::ios::binary | std::ios::trunc);
      if (!f)
        throw std::runtime_error (path + ": cannot create file: " + std::strerror (errno));
      f << text;
      f.flush ();
      ok = f.good ();
    }
    if (!ok)
    {
      fs::remove (tmp, ec);
      throw std::runtime_error (path + ": cannot write (disk full?)");
    }
    fs::rename (tmp, target, ec);
    if (ec)
    {
      fs::remove (tmp, ec);
      throw std::runtime_error (path + ": cannot move into place: " + ec.message ());
    }
  }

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
      if (timer.applicable (s))
        t[StageTimer::key (s)] = {{"mean", timer.mean (s)}, {"max", timer.max (s)}};
      else
        t[StageTimer::key (s)] = nullptr;
    }
    return j.dump (2) + "\n";
  }

  // ---------------------------------------------------------------- pipeline

  namespace
  {
    using Clock = std::chrono::steady_clock;
    double
    msBetween (Clock::time_point a, Clock::time_point b)
    {
      return std::chrono::duration<double, std::milli> (b - a).count ();
    }

  }

  void
  runPipeline (const PipelineConfig &cfg, SequenceReader &reader, RunMetrics &m,
               const ProgressFn &progress, const WarnFn &warn, const ScanReportFn &report)
  {
    const auto t_run = Clock::now ();
    m = RunMetrics ();
    m.filter = cfg.filter;
    m.octree_resolution = cfg.octree_resolution;

    // --threads N: one thread reads the next scan while this one is filtered (reading, parsing
    // and the world transform are about as costly as the filter), N - 1 search. Measured here
    // this beats giving both threads to the search, whose serial steps leave the second idle.
    const bool prefetch = cfg.filter.threads > 1;
    FilterConfig filter_cfg = cfg.filter;
    if (prefetch)
      filter_cfg.threads -= 1;
    auto filter = makeFilter (filter_cfg);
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

    OctoMapBatchSink sink (cfg.octree_resolution, cfg.filter.buffer_scans);
    sink.setProbHitMiss (cfg.prob_hit, cfg.prob_miss);
    sink.setClampingThresholds (cfg.clamp_min, cfg.clamp_max);
    sink.setRaycast (cfg.raycast);
    sink.setMaxRange (cfg.max_range);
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
    ScanPrefetcher::Prepare prepare;
    if (prefetch && ratf)
      prepare = [ratf, pool = detail::RecyclingPool<RangeAwareTemporalFilter<PointXYZIL>::Prepared>::create ()] (
                  const pcl::PointCloud<PointXYZIL> &world) {
        auto p = pool->take ();
        ratf->prepare (world, *p);
        return std::shared_ptr<const void> (std::move (p));
      };
    // With N = 2, one thread filters and the other both reads ahead (kReadAhead scans) and applies
    // the filtered scans' effects: three threads on two cores measured 20-25 % idle, because the
    // scheduler kept each thread on its core and the two that shared one had the most work. With
    // N > 2, N - 1 threads read (several scans at once) and one applies the effects.
    const bool driven = prefetch && cfg.filter.threads == 2;
    ScanPrefetcher source (reader, cfg.world_frame, cfg.skip_bad_files, prefetch, kReadAhead, std::move (prepare),
                           driven ? 0u : std::max (1u, cfg.filter.threads - 1));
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
        const std::shared_ptr<pcl::Indices> kept_ptr = kept_pool->take ();
        pcl::Indices &kept = *kept_ptr;
        const auto t_filter = Clock::now ();
        if (filter)
        {
          if (ratf)
          {
            ratf->setIntensityValid (scan->has_intensity);  // else every intensity reads 0
            ratf->setPrepared (std::static_pointer_cast<const RangeAwareTemporalFilter<PointXYZIL>::Prepared> (item.prepared));
          }
          filter->setInputCloud (world);
          filter->filter (kept);
        }
        else
        {
          kept.clear ();
          for (std::size_t i = 0; i < world->size (); ++i)
          {
            const auto &p = (*world)[i];
            if (std::isfinite (p.x) && std::isfinite (p.y) && std::isfinite (p.z))
              kept.push_back (static_cast<pcl::index_t> (i));
          }
        }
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
            report (m.scans, scan->path.filename ().string (), world->size (),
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
