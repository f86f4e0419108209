// Per-scan time after 10,000 scans against after 1,000, with the machine's drift taken out.
//
// Two pipelines (pcd_filter's default filter and map sink) run over the same looping flight:
// A is taken to scan LONG - P/2 and B to scan SHORT - P/2, then both process P more scans in
// turns, A and B alternating which goes first. LONG and SHORT are multiples of the flight's
// length, so in each turn A and B get the same input scan; the only difference between them is
// the state they have accumulated (buffer, map, allocations). The ratio of their per-scan times
// in the same turns is therefore free of the VM's speed drift, which moves whole runs by up to
// 1.6x over tens of seconds (docs/performance.md).
//
// usage: long_run_pairs DIR [LONG=10000] [SHORT=1000] [PAIRS=400]
//   DIR: a PCD sequence (pcd_simulate output); its length must divide LONG and SHORT.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <arcfilter/filters/filter_factory.h>
#include <arcfilter/map/octomap_batch_sink.h>
#include <arcfilter/io/sequence_reader.h>

namespace
{
  using Cloud = pcl::PointCloud<arcfilter::PointXYZIL>;
  using Clock = std::chrono::steady_clock;

  struct Pipeline
  {
    pcl::FilterIndices<arcfilter::PointXYZIL>::Ptr filter = arcfilter::makeFilter (arcfilter::FilterConfig ());
    arcfilter::OctoMapBatchSink sink{1.0, 2};
    pcl::Indices kept;
    std::size_t done = 0;

    double
    step (const std::vector<Cloud::Ptr> &flight)
    {
      const Cloud::Ptr &w = flight[done++ % flight.size ()];
      const auto t0 = Clock::now ();
      filter->setInputCloud (w);
      filter->filter (kept);
      sink.addScan (*w, kept, w->sensor_origin_.head<3> ());
      return std::chrono::duration<double, std::milli> (Clock::now () - t0).count ();
    }
  };

  double
  median (std::vector<double> v)
  {
    std::nth_element (v.begin (), v.begin () + v.size () / 2, v.end ());
    return v[v.size () / 2];
  }
}

int
main (int argc, char **argv)
{
  if (argc < 2)
  {
    std::fprintf (stderr, "usage: long_run_pairs DIR [LONG=10000] [SHORT=1000] [PAIRS=400]\n");
    return 2;
  }
  const std::size_t long_n = argc > 2 ? std::strtoul (argv[2], nullptr, 10) : 10000;
  const std::size_t short_n = argc > 3 ? std::strtoul (argv[3], nullptr, 10) : 1000;
  const std::size_t pairs = argc > 4 ? std::strtoul (argv[4], nullptr, 10) : 400;
  std::vector<Cloud::Ptr> flight;
  try
  {
    arcfilter::SequenceReader reader (arcfilter::SequenceReader::listInputs ({argv[1]}));
    arcfilter::Scan scan;
    while (reader.next (scan))
    {
      Cloud::Ptr w (new Cloud);
      arcfilter::toWorldFrame (scan, false, *w);
      flight.push_back (w);
    }
  }
  catch (const std::exception &e)
  {
    std::fprintf (stderr, "long_run_pairs: %s\n", e.what ());
    return 1;
  }
  if (flight.empty () || long_n % flight.size () || short_n % flight.size () || pairs / 2 > short_n)
  {
    std::fprintf (stderr, "long_run_pairs: the flight's %zu scans must divide LONG and SHORT, PAIRS/2 <= SHORT\n",
                  flight.size ());
    return 2;
  }
  Pipeline a, b;
  const auto t_warm = Clock::now ();
  while (a.done < long_n - pairs / 2)
    a.step (flight);
  while (b.done < short_n - pairs / 2)
    b.step (flight);
  std::vector<double> ta, tb, ratio;
  for (std::size_t p = 0; p < pairs; ++p)
  {
    double x, y;
    if (p % 2 == 0)
    {
      x = a.step (flight);
      y = b.step (flight);
    }
    else
    {
      y = b.step (flight);
      x = a.step (flight);
    }
    ta.push_back (x);
    tb.push_back (y);
    ratio.push_back (x / y);
  }
  std::printf ("flight %zu scans; A at scans %zu-%zu, B at scans %zu-%zu, %zu turns (%.1f s in all)\n", flight.size (),
               long_n - pairs / 2, long_n + pairs - pairs / 2 - 1, short_n - pairs / 2, short_n + pairs - pairs / 2 - 1,
               pairs, std::chrono::duration<double> (Clock::now () - t_warm).count ());
  std::printf ("per-scan ms, median: after %zu scans %.3f, after %zu scans %.3f; ratio of medians %.3f; "
               "median of per-turn ratios %.3f\n",
               long_n, median (ta), short_n, median (tb), median (ta) / median (tb), median (ratio));
  std::printf ("result long_ms=%.4f short_ms=%.4f ratio_of_medians=%.4f median_turn_ratio=%.4f\n", median (ta),
               median (tb), median (ta) / median (tb), median (ratio));
  std::printf ("map voxels: A %llu, B %llu\n", static_cast<unsigned long long> (a.sink.countOccupiedVoxels ()),
               static_cast<unsigned long long> (b.sink.countOccupiedVoxels ()));
  return 0;
}
