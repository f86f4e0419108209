// ratf in a PCL pipeline: one filter() call per scan, in the world frame, with the sensor's
// position in sensor_origin_. Builds against the installed package (find_package(arcfilter)).
#include <arcfilter/filters/range_aware_temporal_filter.h>

#include <algorithm>
#include <cstdio>
#include <random>

#include <pcl/point_types.h>

int main ()
{
  arcfilter::RangeAwareTemporalFilter<pcl::PointXYZI> ratf;  // VLP-16 geometry by default
  std::mt19937 rng (1);
  std::uniform_real_distribution<float> u (-10.f, 10.f);
  std::size_t arcs_kept = 0, ground_removed = 0;
  for (int s = 0; s < 3; ++s)
  {
    // A ground plane 10 m below the sensor, sampled every 0.1 m, and 30 arc returns 4-9 m above
    // it, at least 3 m apart (the paper measured 3.13 m between an arc return and its nearest).
    auto scan = std::make_shared<pcl::PointCloud<pcl::PointXYZI> > ();
    for (float x = -10.f; x < 10.f; x += 0.1f)
      for (float y = -10.f; y < 10.f; y += 0.1f)
        scan->push_back (pcl::PointXYZI (x, y, -10.f, 50.f));
    const std::size_t ground = scan->size ();
    while (scan->size () < ground + 30)
    {
      const pcl::PointXYZI a (u (rng), u (rng), u (rng) / 4.f - 3.5f, 50.f);
      if (std::all_of (scan->begin () + ground, scan->end (), [&] (const pcl::PointXYZI &b) {
            return (a.getVector3fMap () - b.getVector3fMap ()).norm () >= 3.f; }))
        scan->push_back (a);
    }

    ratf.setInputCloud (scan);
    pcl::Indices kept;
    ratf.filter (kept);
    std::size_t ground_kept = 0;
    for (const auto i : kept)
      ++(static_cast<std::size_t> (i) < ground ? ground_kept : arcs_kept);
    ground_removed += ground - ground_kept;
  }
  std::printf ("arc returns kept: %zu of 90, ground returns removed: %zu\n", arcs_kept, ground_removed);
  return arcs_kept == 0 && ground_removed == 0 ? 0 : 1;
}
