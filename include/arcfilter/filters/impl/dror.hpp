#pragma once

#include <arcfilter/filters/dror.h>

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>
#include <pcl/search/kdtree.h>

#include <arcfilter/filters/impl/radius_count.hpp>

template <typename PointT> void
arcfilter::DROR<PointT>::applyFilter (pcl::Indices &indices)
{
  indices.clear ();
  removed_indices_->clear ();
  if (!(beta_d_ > 0.0) || !(alpha_ > 0.0) || !(sr_min_ >= 0.0) || k_min_ < 1)
  {
    PCL_ERROR ("[arcfilter::%s::applyFilter] need beta_d > 0, alpha > 0, SR_min >= 0, k_min >= 1\n",
               getClassName ().c_str ());
    return;
  }
  if (indices_->empty ())
    return;

  pcl::IndicesPtr all (new pcl::Indices);
  all->reserve (input_->size ());
  for (std::size_t i = 0; i < input_->size (); ++i)
    if (detail::isFinitePoint ((*input_)[i]))
      all->push_back (static_cast<pcl::index_t> (i));

  SearcherPtr searcher = searcher_;
  if (!searcher)
    searcher.reset (new pcl::search::KdTree<PointT> (false));
  if (!all->empty ())
    searcher->setInputCloud (input_, all);

  const Eigen::Vector3f origin = input_->sensor_origin_.template head<3> ();
  const Eigen::Matrix3f to_sensor = input_->sensor_orientation_.conjugate ().toRotationMatrix ();
  pcl::Indices nn;
  std::vector<float> d2;
  indices.reserve (indices_->size ());
  for (const auto index : *indices_)
  {
    const PointT &p = (*input_)[index];
    bool keep = false;
    if (detail::isFinitePoint (p))
    {
      const Eigen::Vector3f s = to_sensor * (p.getVector3fMap () - origin);
      const double r_p = std::sqrt (double (s.x ()) * s.x () + double (s.y ()) * s.y ());
      const double sr = searchRadius (r_p);
      const int found = searcher->radiusSearch (p, sr, nn, d2, static_cast<unsigned> (k_min_));
      keep = (found >= k_min_) != negative_;
    }
    if (keep)
      indices.push_back (index);
    else if (extract_removed_indices_)
      removed_indices_->push_back (index);
  }
}

#define ARCFILTER_INSTANTIATE_DROR(T) template class PCL_EXPORTS arcfilter::DROR<T>;
