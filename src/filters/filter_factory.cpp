#include <arcfilter/filters/dror.h>
#include <arcfilter/filters/dsor.h>
#include <arcfilter/filters/filter_factory.h>
#include <arcfilter/filters/lior.h>
#include <arcfilter/filters/range_aware_temporal_filter.h>
#include <arcfilter/filters/ror.h>
#include <arcfilter/filters/temporal_probabilistic_radius_filter.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace arcfilter
{
  const char *filterTypes () { return "ratf|tprf|lior|ror|dror|dsor|none"; }

  bool filterNeedsIntensity (const FilterConfig &c) { return c.type == "lior"; }

  namespace
  {
    RangeAwareTemporalFilter<PointXYZIL>::Sensor
    ratfSensor (const FilterConfig &c)
    {
      if (!(c.azimuth_resolution_deg > 0.0) || !(c.elevation_step_deg > 0.0))
        throw std::invalid_argument ("--azimuth-resolution and --ring-spacing must be > 0 deg");
      RangeAwareTemporalFilter<PointXYZIL>::Sensor s;
      s.azimuth_step = c.azimuth_resolution_deg * M_PI / 180.0;
      s.elevation_step = c.elevation_step_deg * M_PI / 180.0;
      if (!(c.scan_rate > 0.0) || !std::isfinite (c.scan_rate))
        throw std::invalid_argument ("--scan-rate must be > 0 Hz");
      s.scan_rate = c.scan_rate;
      s.spin_axis = Eigen::Vector3d (c.spin_axis[0], c.spin_axis[1], c.spin_axis[2]);
      if (!(s.spin_axis.norm () > 0.5))
        throw std::invalid_argument ("the spin axis must be a unit vector");
      s.spin_axis.normalize ();
      s.rings = c.rings;
      for (const auto &e : c.ring_gaps_deg)
      {
        if (!(e.second > 0.0) || !std::isfinite (e.first) || !std::isfinite (e.second))
          throw std::invalid_argument ("ring gaps must be > 0 deg");
        s.ring_gaps.emplace_back (e.first * M_PI / 180.0, e.second * M_PI / 180.0);
      }
      std::sort (s.ring_gaps.begin (), s.ring_gaps.end ());
      return s;
    }
  }

  void
  setSensorGeometry (pcl::FilterIndices<PointXYZIL> &filter, const FilterConfig &c)
  {
    if (auto *f = dynamic_cast<RangeAwareTemporalFilter<PointXYZIL> *> (&filter))
    {
      f->setSensor (ratfSensor (c));
      f->setRingSupport (c.ratf_ring_support);
      f->setFreeSpace (c.ratf_free_space);
    }
    else if (auto *d = dynamic_cast<DROR<PointXYZIL> *> (&filter))
    {
      if (!(c.azimuth_resolution_deg > 0.0))
        throw std::invalid_argument ("--azimuth-resolution must be > 0 deg");
      d->setAzimuthResolution (c.azimuth_resolution_deg * M_PI / 180.0);
    }
  }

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
      auto f = std::make_shared<RangeAwareTemporalFilter<PointXYZIL> > ();
      f->setSensor (ratfSensor (c));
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
      f->setMountSupport (c.ratf_mount_support);
      f->setShadowSupport (c.ratf_shadow_support);
      f->setVoxelSize (c.ratf_voxel);
      if (c.ratf_weak_k < 1)
        throw std::invalid_argument ("--ratf-weak-k must be >= 1");
      f->setWeakReturns (c.ratf_weak, static_cast<float> (c.ratf_weak_intensity), c.ratf_weak_k,
                         c.ratf_weak_reference_range);
      // A buffer of one scan is no memory of earlier ones, for ratf as for TPRF.
      f->setTemporalMemory (!c.independent_scans && c.buffer_scans > 1);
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
      f->setBufferScans (c.independent_scans ? 1 : c.buffer_scans);
      f->setBatchMode (c.batch);
      f->setNumberOfThreads (c.threads);
      return f;
    }
    throw std::invalid_argument ("unknown filter '" + c.type + "' (expected " + filterTypes () + ")");
  }
}
