#pragma once

#include <cmath>
#include <limits>

#include <arcfilter/filters/lior.h>
#include <arcfilter/filters/impl/radius_count.hpp>

template <typename PointT> float
arcfilter::LIOR<PointT>::thresholdAt (double range) const
{
  if (!range_dependent_)
    return intensity_threshold_;
  if (range >= detection_range_)
    return -std::numeric_limits<float>::infinity ();
  const double r = std::max (range, 1e-3);
  return static_cast<float> (intensity_threshold_ * (reference_range_ / r) * (reference_range_ / r));
}

template <typename PointT> void
arcfilter::LIOR<PointT>::applyFilter (pcl::Indices &indices)
{
  indices.clear ();
  removed_indices_->clear ();
  if (!(search_radius_ > 0.0) || min_neighbors_ < 0)
  {
    PCL_ERROR ("[arcfilter::%s::applyFilter] radius must be > 0 and K >= 0 (got r = %g, K = %d)\n",
               getClassName ().c_str (), search_radius_, min_neighbors_);
    return;
  }
  if (indices_->empty ())
    return;

  // The k-d tree is built lazily: a scan without low-intensity points needs none.
  std::unique_ptr<detail::RadiusCounter<PointT> > counter;
  const Eigen::Vector3f origin = input_->sensor_origin_.template head<3> ();
  indices.reserve (indices_->size ());
  for (const auto index : *indices_)
  {
    const PointT &p = (*input_)[index];
    bool keep = false;
    if (detail::isFinitePoint (p))
    {
      const double range = range_dependent_ ? (p.getVector3fMap () - origin).norm () : 0.0;
      // A NaN intensity is not "at or above the threshold": it is a candidate.
      bool inlier = p.intensity >= thresholdAt (range);
      if (!inlier)
      {
        if (!counter)
          counter.reset (new detail::RadiusCounter<PointT> (searcher_, input_, search_radius_, min_neighbors_));
        inlier = counter->hasEnoughNeighbors (index);
      }
      keep = inlier != negative_;
    }
    if (keep)
      indices.push_back (index);
    else if (extract_removed_indices_)
      removed_indices_->push_back (index);
  }
}

#define ARCFILTER_INSTANTIATE_LIOR(T) template class PCL_EXPORTS arcfilter::LIOR<T>;
