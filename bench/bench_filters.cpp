// Stock PCL against arcfilter's own search paths, in the same run, and ratf's time per scan.
//
//   bench_filters --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// Data: simulated VLP-16 scans (16 rings, -15..+15 deg every 2 deg, 0.2 deg azimuth, ray cast
// against a ground plane, buildings and poles, a moving sensor and a few arc-like particles) and
// the KITTI frames of ../shared/data/kitti00 (skipped when absent). Every benchmark iteration is
// one scan of a sequence (cycled); stateful filters keep their buffer across iterations. The
// counters give the median and maximum time of one iteration within a run (the tail target).
// At the end, a table of medians and ratios (baseline / ours) of this run is printed.
#include <arcfilter/map/octomap_batch_sink.h>
#include <arcfilter/point_types.h>
#include <arcfilter/filters/range_aware_temporal_filter.h>
#include <arcfilter/filters/ror.h>
#include <arcfilter/filters/temporal_probabilistic_radius_filter.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <benchmark/benchmark.h>
#include <octomap/OcTree.h>
#include <pcl/filters/radius_outlier_removal.h>
#include <pcl/io/pcd_io.h>
#include <pcl/search/kdtree.h>

namespace
{
  using Cloud = pcl::PointCloud<pcl::PointXYZ>;
  using Clock = std::chrono::steady_clock;

  struct Sequence
  {
    std::string name;
    std::vector<Cloud::Ptr> scans;
    std::vector<Eigen::Vector3f> origins;
    std::vector<pcl::Indices> kept;  // TPRF decisions, for the map benchmarks
    std::vector<pcl::PointCloud<arcfilter::PointXYZIL>::Ptr> labelled;
  };

  // ---------------------------------------------------------------- VLP-16-like scans
  struct Box { float x0, x1, y0, y1, z0, z1; };
  struct Pole { float x, y, r, h; };

  bool
  hitBox (const Eigen::Vector3f &o, const Eigen::Vector3f &d, const Box &b, float &t)
  {
    float t0 = 0.f, t1 = 1e30f;
    const float lo[3] = {b.x0, b.y0, b.z0}, hi[3] = {b.x1, b.y1, b.z1};
    for (int a = 0; a < 3; ++a)
    {
      if (std::fabs (d[a]) < 1e-9f)
      {
        if (o[a] < lo[a] || o[a] > hi[a])
          return false;
        continue;
      }
      float ta = (lo[a] - o[a]) / d[a], tb = (hi[a] - o[a]) / d[a];
      if (ta > tb)
        std::swap (ta, tb);
      t0 = std::max (t0, ta);
      t1 = std::min (t1, tb);
      if (t0 > t1)
        return false;
    }
    t = t0;
    return t0 > 0.f;
  }

  bool
  hitPole (const Eigen::Vector3f &o, const Eigen::Vector3f &d, const Pole &p, float &t)
  {
    const float ox = o.x () - p.x, oy = o.y () - p.y;
    const float a = d.x () * d.x () + d.y () * d.y ();
    if (a < 1e-12f)
      return false;
    const float b = 2.f * (ox * d.x () + oy * d.y ()), c = ox * ox + oy * oy - p.r * p.r;
    const float disc = b * b - 4.f * a * c;
    if (disc < 0.f)
      return false;
    t = (-b - std::sqrt (disc)) / (2.f * a);
    const float z = o.z () + t * d.z ();
    return t > 0.f && z >= 0.f && z <= p.h;
  }

  Sequence
  vlp16Sequence (int scans)
  {
    Sequence seq;
    seq.name = "vlp16";
    const std::vector<Box> boxes = {{15.f, 35.f, 8.f, 18.f, 0.f, 9.f}, {-30.f, -18.f, -25.f, -10.f, 0.f, 14.f},
                                    {5.f, 9.f, -12.f, -8.f, 0.f, 3.f}, {-12.f, -6.f, 6.f, 9.f, 0.f, 2.5f}};
    const std::vector<Pole> poles = {{10.f, 3.f, 0.3f, 12.f}, {-5.f, -4.f, 0.25f, 10.f}, {25.f, -6.f, 0.4f, 15.f},
                                     {-20.f, 5.f, 0.3f, 12.f}};
    std::mt19937 rng (7);
    std::normal_distribution<float> noise (0.f, 0.01f);
    std::uniform_real_distribution<float> u (-15.f, 15.f);
    const float pi = 3.14159265358979f;
    for (int s = 0; s < scans; ++s)
    {
      const Eigen::Vector3f o (0.1f * s, 0.02f * s, 2.0f);
      Cloud::Ptr c (new Cloud);
      for (int ring = 0; ring < 16; ++ring)
      {
        const float e = (-15.f + 2.f * ring) * pi / 180.f;
        for (int col = 0; col < 1800; ++col)
        {
          const float a = (0.2f * col + 0.05f * s) * pi / 180.f;
          const Eigen::Vector3f d (std::cos (e) * std::cos (a), std::cos (e) * std::sin (a), std::sin (e));
          float best = 100.f, t;
          if (d.z () < 0.f)
            best = std::min (best, -o.z () / d.z ());
          for (const auto &b : boxes)
            if (hitBox (o, d, b, t))
              best = std::min (best, t);
          for (const auto &p : poles)
            if (hitPole (o, d, p, t))
              best = std::min (best, t);
          if (best >= 100.f)
            continue;
          const Eigen::Vector3f p = o + (best + noise (rng)) * d;
          c->push_back (pcl::PointXYZ (p.x (), p.y (), p.z ()));
        }
      }
      for (int i = 0; i < 40; ++i)  // transient arc-like particles near the sensor
        c->push_back (pcl::PointXYZ (o.x () + u (rng), o.y () + u (rng), o.z () + 3.f + 0.5f * u (rng)));
      c->sensor_origin_ = Eigen::Vector4f (o.x (), o.y (), o.z (), 0.f);
      seq.scans.push_back (c);
      seq.origins.push_back (o);
    }
    return seq;
  }

  Sequence
  kittiSequence ()
  {
    Sequence seq;
    seq.name = "kitti";
    const std::filesystem::path dir = std::filesystem::path (ARCFILTER_SHARED_DATA_DIR) / "kitti00";
    std::error_code ec;
    if (!std::filesystem::is_directory (dir, ec))
      return seq;
    std::vector<std::filesystem::path> files;
    for (const auto &e : std::filesystem::directory_iterator (dir))
      if (e.path ().extension () == ".pcd")
        files.push_back (e.path ());
    std::sort (files.begin (), files.end ());
    if (files.size () > 10)
      files.resize (10);
    for (const auto &f : files)
    {
      Cloud::Ptr c (new Cloud);
      if (pcl::io::loadPCDFile<pcl::PointXYZ> (f.string (), *c) == 0 && !c->empty ())
      {
        // The points stay in the sensor frame (the frames are not registered here): the sensor
        // is at the origin, as ratf measures ranges from sensor_origin_.
        c->sensor_origin_ = Eigen::Vector4f::Zero ();
        c->sensor_orientation_ = Eigen::Quaternionf::Identity ();
        seq.scans.push_back (c);
        seq.origins.emplace_back (0.f, 0.f, 0.f);
      }
    }
    return seq;
  }

  std::vector<Sequence> &
  sequences ()
  {
    static std::vector<Sequence> s;
    return s;
  }

  // ---------------------------------------------------------------- helpers
  double
  msSince (Clock::time_point t0)
  {
    return std::chrono::duration<double, std::milli> (Clock::now () - t0).count ();
  }

  // Median (upper of the two middle ones) and maximum of a non-empty set; reorders it.
  std::pair<double, double>
  medianAndMax (std::vector<double> &v)
  {
    const double mx = *std::max_element (v.begin (), v.end ());
    std::nth_element (v.begin (), v.begin () + v.size () / 2, v.end ());
    return {v[v.size () / 2], mx};
  }

  void
  tailCounters (benchmark::State &state, std::vector<double> &times)
  {
    if (times.empty ())
      return;
    const auto [med, mx] = medianAndMax (times);
    state.counters["iter_median_ms"] = med;
    state.counters["iter_max_ms"] = mx;
    state.counters["max_over_median"] = mx / med;
  }

  constexpr double kRadius = 1.5;
  constexpr int kK = 2;

  void
  configure (arcfilter::TemporalProbabilisticRadiusFilter<pcl::PointXYZ> &f)
  {
    f.setRadiusSearch (kRadius);
    f.setMinNeighborsInRadius (kK);
    f.setBufferScans (2);
  }

  // ---------------------------------------------------------------- TPRF
  void
  BM_TPRF (benchmark::State &state, const Sequence *seq, bool pcl_tree, unsigned threads)
  {
    arcfilter::TemporalProbabilisticRadiusFilter<pcl::PointXYZ> f;
    configure (f);
    if (pcl_tree)
      f.setSearchMethod (pcl::search::KdTree<pcl::PointXYZ>::Ptr (new pcl::search::KdTree<pcl::PointXYZ> (false)));
    f.setNumberOfThreads (threads);
    pcl::Indices kept;
    std::size_t s = 0;
    for (int w = 0; w < 2; ++w, ++s)  // fill the buffer
    {
      f.setInputCloud (seq->scans[s % seq->scans.size ()]);
      f.filter (kept);
    }
    std::vector<double> times;
    std::size_t points = 0;
    double t_update = 0, t_build = 0, t_search = 0;
    for (auto _ : state)
    {
      const auto t0 = Clock::now ();
      f.setInputCloud (seq->scans[s % seq->scans.size ()]);
      f.filter (kept);
      times.push_back (msSince (t0));
      t_update += f.getLastTimings ().buffer_update_ms;
      t_build += f.getLastTimings ().buffer_construction_ms;
      t_search += f.getLastTimings ().search_ms;
      points += seq->scans[s % seq->scans.size ()]->size ();
      ++s;
      benchmark::DoNotOptimize (kept.data ());
    }
    const double n_it = static_cast<double> (std::max<std::size_t> (1, times.size ()));
    state.counters["points_per_scan"] = static_cast<double> (points) / n_it;
    state.counters["update_ms"] = t_update / n_it;
    state.counters["build_ms"] = t_build / n_it;
    state.counters["search_ms"] = t_search / n_it;
    tailCounters (state, times);
  }

  // ---------------------------------------------------------------- ratf
  void
  BM_RATF (benchmark::State &state, const Sequence *seq)
  {
    arcfilter::RangeAwareTemporalFilter<pcl::PointXYZ> f;
    if (seq->name == "kitti")
    {
      // The HDL-64E at 10 Hz, as the accuracy runs give it.
      arcfilter::RangeAwareTemporalFilter<pcl::PointXYZ>::Sensor s;
      s.azimuth_step = 0.18 * M_PI / 180.0;
      s.elevation_step = 0.4 * M_PI / 180.0;
      f.setSensor (s);
    }
    pcl::Indices kept;
    std::vector<double> times;
    std::size_t s = 0;
    for (auto _ : state)
    {
      const auto t0 = Clock::now ();
      f.setInputCloud (seq->scans[s++ % seq->scans.size ()]);
      f.filter (kept);
      times.push_back (msSince (t0));
      benchmark::DoNotOptimize (kept.data ());
    }
    tailCounters (state, times);
  }

  // ---------------------------------------------------------------- ROR
  void
  BM_ROR (benchmark::State &state, const Sequence *seq, bool pcl_ror, unsigned threads)
  {
    std::vector<double> times;
    pcl::Indices kept;
    std::size_t s = 0;
    arcfilter::ROR<pcl::PointXYZ> ours;
    ours.setRadiusSearch (kRadius);
    ours.setMinNeighborsInRadius (kK);
    ours.setNumberOfThreads (threads);
    for (auto _ : state)
    {
      const auto &cloud = seq->scans[s++ % seq->scans.size ()];
      const auto t0 = Clock::now ();
      if (pcl_ror)
      {
        pcl::RadiusOutlierRemoval<pcl::PointXYZ> ror;
        ror.setInputCloud (cloud);
        ror.setRadiusSearch (kRadius);
        ror.setMinNeighborsInRadius (kK);
        ror.filter (kept);
      }
      else
      {
        ours.setInputCloud (cloud);
        ours.filter (kept);
      }
      times.push_back (msSince (t0));
      benchmark::DoNotOptimize (kept.data ());
    }
    tailCounters (state, times);
  }

  // ---------------------------------------------------------------- OctoMap
  void
  BM_Map (benchmark::State &state, const Sequence *seq, int mode)
  {
    // mode 0: updateNode per kept point; 1: OctoMapBatchSink; 2: OctoMapBatchSink + raycast
    octomap::OcTree tree (1.0);
    arcfilter::OctoMapBatchSink sink (1.0, 2);  // the pipeline default: one batch per M = 2 scans
    sink.setRaycast (mode == 2);
    std::vector<double> times;
    std::size_t s = 0;
    for (auto _ : state)
    {
      const std::size_t i = s++ % seq->scans.size ();
      const auto t0 = Clock::now ();
      if (mode == 0)
      {
        const auto &c = *seq->scans[i];
        for (const auto k : seq->kept[i])
          tree.updateNode (octomap::point3d (c[k].x, c[k].y, c[k].z), true);
      }
      else
        sink.addScan (*seq->labelled[i], seq->kept[i], seq->origins[i]);
      times.push_back (msSince (t0));
    }
    // The sink updates the tree once per batch of M = 2 scans, so its per-scan times alternate
    // between buffering and the batch's update; the batch is its unit of work.
    std::vector<double> batches;
    for (std::size_t b = 0; b + 1 < times.size (); b += 2)
      batches.push_back (times[b] + times[b + 1]);
    if (!batches.empty ())
    {
      const auto [med, mx] = medianAndMax (batches);
      state.counters["batch_max_over_median"] = mx / med;
    }
    tailCounters (state, times);
  }

  // ---------------------------------------------------------------- same-run summary
  class Collector : public benchmark::ConsoleReporter
  {
    public:
      std::map<std::string, double> ms;  // name -> median (or single run) real time, ms
      void
      ReportRuns (const std::vector<Run> &runs) override
      {
        ConsoleReporter::ReportRuns (runs);
        for (const auto &r : runs)
        {
          std::string base = r.run_name.str ();
          const auto rt = base.find ("/real_time");
          if (rt != std::string::npos)
            base.erase (rt, 10);
          if (r.run_type == Run::RT_Aggregate && r.aggregate_name != "median")
            continue;
          double t = r.GetAdjustedRealTime ();
          // time unit is ms for every benchmark here
          if (r.run_type == Run::RT_Aggregate || !ms.count (base))
            ms[base] = t;
        }
      }
  };

  std::string
  stripAggregate (const std::string &name)
  {
    const auto p = name.rfind ("_median");
    return p == std::string::npos ? name : name.substr (0, p);
  }
}

int
main (int argc, char **argv)
{
  benchmark::Initialize (&argc, argv);
  sequences ().push_back (vlp16Sequence (20));
  auto kitti = kittiSequence ();
  if (!kitti.scans.empty ())
    sequences ().push_back (std::move (kitti));
  else
    std::fprintf (stderr, "../shared/data/kitti00 absent: KITTI benchmarks skipped\n");

  // Decisions feeding the map benchmarks, and a check that both paths agree.
  for (auto &seq : sequences ())
  {
    arcfilter::TemporalProbabilisticRadiusFilter<pcl::PointXYZ> fast, tree;
    configure (fast);
    configure (tree);
    tree.setSearchMethod (pcl::search::KdTree<pcl::PointXYZ>::Ptr (new pcl::search::KdTree<pcl::PointXYZ> (false)));
    std::size_t diff = 0, ror_diff = 0, points = 0;
    for (const auto &c : seq.scans)
    {
      pcl::Indices a, b;
      fast.setInputCloud (c);
      fast.filter (a);
      tree.setInputCloud (c);
      tree.filter (b);
      diff += a != b;
      seq.kept.push_back (a);
      pcl::PointCloud<arcfilter::PointXYZIL>::Ptr l (new pcl::PointCloud<arcfilter::PointXYZIL>);
      for (const auto &p : *c)
        l->push_back (arcfilter::PointXYZIL (p.x, p.y, p.z, 0.f, 0u));
      seq.labelled.push_back (l);
      arcfilter::ROR<pcl::PointXYZ> ours;
      ours.setInputCloud (c);
      ours.setRadiusSearch (kRadius);
      ours.setMinNeighborsInRadius (kK);
      pcl::RadiusOutlierRemoval<pcl::PointXYZ> ref;
      ref.setInputCloud (c);
      ref.setRadiusSearch (kRadius);
      ref.setMinNeighborsInRadius (kK);
      ref.filter (a);
      ours.filter (b);
      ror_diff += a != b;
      points += c->size ();
    }
    std::printf ("%s: %zu scans, %.0f points/scan; TPRF grid vs pcl KdTree: %zu scans differ; "
                 "ROR vs pcl::RadiusOutlierRemoval: %zu scans differ\n",
                 seq.name.c_str (), seq.scans.size (), static_cast<double> (points) / seq.scans.size (), diff, ror_diff);
  }

  for (const auto &seq : sequences ())
  {
    const Sequence *p = &seq;
    const std::string n = seq.name;
    auto reg = [] (benchmark::internal::Benchmark *b) { b->Unit (benchmark::kMillisecond)->UseRealTime (); };
    reg (benchmark::RegisterBenchmark (("RATF/" + n + "/t1").c_str (), BM_RATF, p));
    reg (benchmark::RegisterBenchmark (("TPRF/" + n + "/pcl_kdtree").c_str (), BM_TPRF, p, true, 1u));
    reg (benchmark::RegisterBenchmark (("TPRF/" + n + "/grid_t1").c_str (), BM_TPRF, p, false, 1u));
    reg (benchmark::RegisterBenchmark (("TPRF/" + n + "/grid_t2").c_str (), BM_TPRF, p, false, 2u));
    reg (benchmark::RegisterBenchmark (("ROR/" + n + "/pcl_RadiusOutlierRemoval").c_str (), BM_ROR, p, true, 1u));
    reg (benchmark::RegisterBenchmark (("ROR/" + n + "/grid_t1").c_str (), BM_ROR, p, false, 1u));
    reg (benchmark::RegisterBenchmark (("ROR/" + n + "/grid_t2").c_str (), BM_ROR, p, false, 2u));
    reg (benchmark::RegisterBenchmark (("Map/" + n + "/updateNode_per_point").c_str (), BM_Map, p, 0));
    reg (benchmark::RegisterBenchmark (("Map/" + n + "/batch_sink").c_str (), BM_Map, p, 1));
    reg (benchmark::RegisterBenchmark (("Map/" + n + "/batch_sink_raycast").c_str (), BM_Map, p, 2));
  }

  Collector collector;
  benchmark::RunSpecifiedBenchmarks (&collector);

  std::map<std::string, double> ms;
  for (const auto &kv : collector.ms)
    ms[stripAggregate (kv.first)] = kv.second;
  auto get = [&] (const std::string &k) { auto it = ms.find (k); return it == ms.end () ? -1.0 : it->second; };
  std::printf ("\n| data | stage | baseline | ms | ours | ms | ratio |\n|---|---|---|---|---|---|---|\n");
  for (const auto &seq : sequences ())
  {
    const std::string n = seq.name;
    struct Row { const char *stage, *base, *ours; };
    const Row rows[] = {{"TPRF", "pcl_kdtree", "grid_t1"}, {"TPRF", "pcl_kdtree", "grid_t2"},
                        {"TPRF", "grid_t1", "grid_t2"},
                        {"ROR", "pcl_RadiusOutlierRemoval", "grid_t1"}, {"ROR", "pcl_RadiusOutlierRemoval", "grid_t2"},
                        {"Map", "updateNode_per_point", "batch_sink"},
                        {"Map", "batch_sink", "batch_sink_raycast"}};
    for (const auto &r : rows)
    {
      const double b = get (std::string (r.stage) + "/" + n + "/" + r.base);
      const double o = get (std::string (r.stage) + "/" + n + "/" + r.ours);
      if (b < 0 || o < 0)
        continue;
      std::printf ("| %s | %s | %s | %.3f | %s | %.3f | %.2fx |\n", n.c_str (), r.stage, r.base, b, r.ours, o, b / o);
    }
  }
  benchmark::Shutdown ();
  return 0;
}
