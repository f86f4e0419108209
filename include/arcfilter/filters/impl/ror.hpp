#pragma once

#include <arcfilter/filters/ror.h>
#include <arcfilter/filters/impl/radius_count.hpp>

template <typename PointT> void
arcfilter::ROR<PointT>::applyFilter (pcl::Indices &indices)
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

  if (!searcher_ && !input_->isOrganized ())
  {
    // Grid path: finite points only (a k-d tree skips the others too).
    const std::size_t n = input_->size ();
    xyz_.resize (3 * n);
    ids_.clear ();
    for (std::size_t i = 0; i < n; ++i)
    {
      const PointT &p = (*input_)[i];
      if (!detail::isFinitePoint (p))
        continue;
      xyz_[3 * i] = p.x; xyz_[3 * i + 1] = p.y; xyz_[3 * i + 2] = p.z;
      ids_.push_back (static_cast<std::uint32_t> (i));
    }
    need_.assign (n, 0);
    keep_.assign (n, 0);
    for (const auto index : *indices_)
      if (index >= 0 && static_cast<std::size_t> (index) < n)
        need_[index] = 1;
    if (min_neighbors_ <= 0)
      std::fill (keep_.begin (), keep_.end (), 1);
    else if (!ids_.empty ())
    {
      grid_.build (xyz_.data (), 3, ids_.data (), ids_.size (), search_radius_ * (1.0 + 1e-5) + 1e-6, threads_);
      detail::radiusDecide (grid_, search_radius_, min_neighbors_, need_.data (), keep_.data (), threads_);
    }
    indices.reserve (indices_->size ());
    if (extract_removed_indices_)
      removed_indices_->reserve (indices_->size ());
    for (const auto index : *indices_)
    {
      const bool keep = detail::isFinitePoint ((*input_)[index]) && ((keep_[index] != 0) != negative_);
      if (keep)
        indices.push_back (index);
      else if (extract_removed_indices_)
        removed_indices_->push_back (index);
    }
    return;
  }

  detail::RadiusCounter<PointT> counter (searcher_, input_, search_radius_, min_neighbors_);
  indices.reserve (indices_->size ());
  if (extract_removed_indices_)
    removed_indices_->reserve (indices_->size ());

  for (const auto index : *indices_)
  {
    bool keep = false;
    if (detail::isFinitePoint ((*input_)[index]))
      keep = counter.hasEnoughNeighbors (index) != negative_;
    if (keep)
      indices.push_back (index);
    else if (extract_removed_indices_)
      removed_indices_->push_back (index);
  }
}

#define ARCFILTER_INSTANTIATE_ROR(T) template class PCL_EXPORTS arcfilter::ROR<T>;
