#pragma once

#include <arcfilter/filters/dsor.h>

#include <cmath>
#include <limits>

#include <pcl/search/kdtree.h>

#include <arcfilter/filters/impl/radius_count.hpp>

template <typename PointT> void
arcfilter::DSOR<PointT>::applyFilter (pcl::Indices &indices)
{
  indices.clear ();
  removed_indices_->clear ();
  threshold_ = 0.0;
  if (k_ < 2 || !(r_mul_ > 0.0) || !std::isfinite (s_))
  {
    PCL_ERROR ("[arcfilter::%s::applyFilter] need k >= 2, r_mul > 0 and a finite s\n", getClassName ().c_str ());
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

  // Pass 1: mean distance to the k - 1 nearest other points.
  const double inf = std::numeric_limits<double>::infinity ();
  std::vector<double> mean_d (indices_->size (), inf);
  double sum = 0.0, sq_sum = 0.0;
  std::size_t n = 0;
  pcl::Indices nn;
  std::vector<float> d2;
  for (std::size_t j = 0; j < indices_->size (); ++j)
  {
    const PointT &p = (*input_)[(*indices_)[j]];
    if (!detail::isFinitePoint (p) || all->empty ())
      continue;
    const int found = searcher->nearestKSearch (p, k_, nn, d2);
    if (found < k_)
      continue;
    // The first result is the point itself (distance 0) or an exact duplicate of it.
    double acc = 0.0;
    for (int q = 1; q < k_; ++q)
      acc += std::sqrt (static_cast<double> (d2[q]));
    mean_d[j] = acc / (k_ - 1);
    sum += mean_d[j];
    sq_sum += mean_d[j] * mean_d[j];
    ++n;
  }
  double mu = n ? sum / n : 0.0;
  double sigma = n > 1 ? std::sqrt (std::max (0.0, (sq_sum - sum * sum / n) / (n - 1))) : 0.0;
  threshold_ = mu + s_ * sigma;

  // Pass 2: range-scaled threshold.
  const Eigen::Vector3f origin = input_->sensor_origin_.template head<3> ();
  indices.reserve (indices_->size ());
  for (std::size_t j = 0; j < indices_->size (); ++j)
  {
    const auto index = (*indices_)[j];
    const PointT &p = (*input_)[index];
    bool keep = false;
    if (detail::isFinitePoint (p))
    {
      const double range = (p.getVector3fMap () - origin).norm ();
      keep = (mean_d[j] < threshold_ * r_mul_ * range) != negative_;
    }
    if (keep)
      indices.push_back (index);
    else if (extract_removed_indices_)
      removed_indices_->push_back (index);
  }
}

#define ARCFILTER_INSTANTIATE_DSOR(T) template class PCL_EXPORTS arcfilter::DSOR<T>;
