#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <pcl/search/kdtree.h>

#include <arcfilter/filters/temporal_probabilistic_radius_filter.h>
#include <arcfilter/filters/impl/radius_count.hpp>

template <typename PointT>
arcfilter::TemporalProbabilisticRadiusFilter<PointT>::TemporalProbabilisticRadiusFilter (
    bool extract_removed_indices)
  : pcl::FilterIndices<PointT> (extract_removed_indices), buffer_ (2)
{
  filter_name_ = "TemporalProbabilisticRadiusFilter";
}

template <typename PointT> void
arcfilter::TemporalProbabilisticRadiusFilter<PointT>::setRadiusSearch (double radius)
{
  if (!(radius > 0.0) || !std::isfinite (radius))
    throw std::invalid_argument ("TemporalProbabilisticRadiusFilter: radius must be a positive number of metres, got " + std::to_string (radius));
  radius_ = radius;
}

template <typename PointT> void
arcfilter::TemporalProbabilisticRadiusFilter<PointT>::setMinNeighborsInRadius (int k)
{
  if (k < 1)
    throw std::invalid_argument ("TemporalProbabilisticRadiusFilter: K must be >= 1, got " + std::to_string (k));
  k_ = k;
}

template <typename PointT> void
arcfilter::TemporalProbabilisticRadiusFilter<PointT>::setBeta (double beta)
{
  if (!(beta >= 0.0) || !std::isfinite (beta))
    throw std::invalid_argument ("TemporalProbabilisticRadiusFilter: beta must be >= 0 metres, got " + std::to_string (beta));
  beta_ = beta;
}

template <typename PointT> void
arcfilter::TemporalProbabilisticRadiusFilter<PointT>::setProbabilityFloor (double p_floor)
{
  if (!(p_floor >= 0.0 && p_floor <= 1.0))
    throw std::invalid_argument ("TemporalProbabilisticRadiusFilter: p_floor must be in [0, 1], got " + std::to_string (p_floor));
  p_floor_ = p_floor;
}

template <typename PointT> void
arcfilter::TemporalProbabilisticRadiusFilter<PointT>::setBufferScans (std::size_t scans)
{
  if (scans < 1)
    throw std::invalid_argument ("TemporalProbabilisticRadiusFilter: the buffer must hold at least one scan");
  buffer_.setCapacity (scans);
  std::fill (grid_cell_.begin (), grid_cell_.end (), -1.0);
  batch_released_ = false;
  pending_candidates_.clear ();
  pending_sizes_.clear ();
  buffer_.clear ();
}

template <typename PointT> void
arcfilter::TemporalProbabilisticRadiusFilter<PointT>::setBufferDuration (double tau, double scan_rate_hz,
                                                                       double noise_lifetime, double alpha_min)
{
  if (!(scan_rate_hz > 0.0) || !std::isfinite (scan_rate_hz))
    throw std::invalid_argument ("setBufferDuration: scan rate must be > 0 Hz, got " + std::to_string (scan_rate_hz));
  if (!(tau > 0.0) || !std::isfinite (tau))
    throw std::invalid_argument ("setBufferDuration: tau_buffer must be > 0 s, got " + std::to_string (tau));
  const double dt = 1.0 / scan_rate_hz;
  constexpr double eps = 1e-6;
  if (tau > noise_lifetime + eps)
    throw std::invalid_argument ("setBufferDuration: tau_buffer = " + std::to_string (tau) +
                                 " s exceeds the noise lifetime tau_n = " + std::to_string (noise_lifetime) +
                                 " s (Eq. 4: tau_buffer <= tau_n)");
  if (tau < alpha_min * dt - eps)
    throw std::invalid_argument ("setBufferDuration: tau_buffer = " + std::to_string (tau) +
                                 " s is below alpha_min * dt = " + std::to_string (alpha_min * dt) +
                                 " s (Eq. 5: tau_buffer >= alpha_min / f_scan)");
  const auto scans = static_cast<std::size_t> (std::floor (tau * scan_rate_hz + eps));
  if (scans < 1)
    throw std::invalid_argument ("setBufferDuration: tau_buffer = " + std::to_string (tau) +
                                 " s is shorter than one scan period (" + std::to_string (dt) + " s)");
  setBufferScans (scans);
}

template <typename PointT> void
arcfilter::TemporalProbabilisticRadiusFilter<PointT>::reset ()
{
  buffer_.clear ();
  std::fill (grid_cell_.begin (), grid_cell_.end (), -1.0);
  batch_released_ = false;
  pending_candidates_.clear ();
  pending_sizes_.clear ();
  next_sequence_ = 0;
  released_ = false;
  recycleReleased ();
  released_sequences_.clear ();
}

template <typename PointT> double
arcfilter::TemporalProbabilisticRadiusFilter<PointT>::keepProbability (double d2, double radius,
                                                                     double beta, double p_floor)
{
  return detail::tprfKeepProbability (d2, radius, beta, p_floor);
}

template <typename PointT> double
arcfilter::TemporalProbabilisticRadiusFilter<PointT>::hash (std::uint64_t sequence, std::uint32_t index)
{
  return detail::tprfHash (sequence, index);
}

template <typename PointT> void
arcfilter::TemporalProbabilisticRadiusFilter<PointT>::syncGrids ()
{
  rule_.configure (radius_, getBeta (), p_floor_, k_);
  const double cell = rule_.cellSize ();
  const std::size_t m = buffer_.size ();
  grid_order_.assign (m, nullptr);
  // Keep the grids of scans still buffered; every other grid is free for reuse.
  std::vector<char> used (grids_.size (), 0);
  for (std::size_t j = 0; j < m; ++j)
    for (std::size_t g = 0; g < grids_.size (); ++g)
      if (!used[g] && grid_cell_[g] == cell && grid_sequence_[g] == buffer_.scan (j).sequence)
      {
        used[g] = 1;
        grid_order_[j] = &grids_[g];
        break;
      }
  static_assert (sizeof (pcl::PointXYZ) == 4 * sizeof (float), "pcl::PointXYZ is x, y, z, padding");
  for (std::size_t j = 0; j < m; ++j)
  {
    if (grid_order_[j])
      continue;
    std::size_t g = 0;
    while (g < grids_.size () && used[g])
      ++g;
    if (g == grids_.size ())
    {
      // Growing the pool moves the grids: re-point the ones already chosen.
      std::vector<std::ptrdiff_t> chosen (m, -1);
      for (std::size_t i = 0; i < m; ++i)
        if (grid_order_[i])
          chosen[i] = grid_order_[i] - grids_.data ();
      grids_.emplace_back ();
      grid_sequence_.push_back (0);
      grid_cell_.push_back (-1.0);
      used.push_back (0);
      for (std::size_t i = 0; i < m; ++i)
        if (chosen[i] >= 0)
          grid_order_[i] = &grids_[static_cast<std::size_t> (chosen[i])];
    }
    const auto &pts = buffer_.points (j);
    grids_[g].build (pts.empty () ? nullptr : &pts[0].x, 4, pts.size (), cell, threads_);
    grid_sequence_[g] = buffer_.scan (j).sequence;
    grid_cell_[g] = cell;
    used[g] = 1;
    grid_order_[j] = &grids_[g];
  }
}

template <typename PointT> void
arcfilter::TemporalProbabilisticRadiusFilter<PointT>::judgeScanGrid (std::size_t j, const pcl::Indices &candidates,
                                                                     std::size_t input_size, pcl::Indices &kept,
                                                                     pcl::Indices *removed)
{
  const auto &scan = buffer_.scan (j);
  const std::size_t slots = scan.source_indices.size ();
  position_.assign (input_size, -1);
  for (std::size_t p = 0; p < slots; ++p)
    position_[scan.source_indices[p]] = static_cast<int> (p);
  need_.assign (slots, 0);
  keep_.assign (slots, 0);
  for (const auto index : candidates)
    if (index >= 0 && static_cast<std::size_t> (index) < input_size && position_[index] >= 0)
      need_[position_[index]] = 1;
  static_assert (sizeof (pcl::index_t) == sizeof (std::int32_t), "32-bit pcl indices");
  if (slots > 0)
    detail::tprfDecide (grid_order_, j, rule_, scan.sequence, need_.data (),
                        reinterpret_cast<const std::int32_t *> (scan.source_indices.data ()), keep_.data (), threads_);
  kept.clear ();
  kept.reserve (candidates.size ());
  for (const auto index : candidates)
  {
    const int self = (index >= 0 && static_cast<std::size_t> (index) < input_size) ? position_[index] : -1;
    const bool keep = self >= 0 && ((keep_[self] != 0) != negative_);
    if (keep)
      kept.push_back (index);
    else if (removed)
      removed->push_back (index);
  }
}

template <typename PointT> void
arcfilter::TemporalProbabilisticRadiusFilter<PointT>::judgeScan (std::size_t j, const pcl::Indices &candidates,
                                                                 std::size_t input_size, pcl::Indices &kept,
                                                                 pcl::Indices *removed)
{
  if (!searcher_)
  {
    judgeScanGrid (j, candidates, input_size, kept, removed);
    return;
  }
  const auto &scan = buffer_.scan (j);
  position_.assign (input_size, -1);
  for (std::size_t p = 0; p < scan.source_indices.size (); ++p)
    position_[scan.source_indices[p]] = static_cast<int> (scan.offset + p);

  const double beta = getBeta ();
  const int want = k_ + 1;  // the query itself is in the buffer
  nn_indices_.resize (want);
  nn_dists_.resize (want);

  kept.clear ();
  kept.reserve (candidates.size ());
  for (const auto index : candidates)
  {
    const int self = (index >= 0 && static_cast<std::size_t> (index) < input_size) ? position_[index] : -1;
    bool keep = false;
    if (self >= 0)
    {
      const int found = searcher_->nearestKSearch (self, want, nn_indices_, nn_dists_);
      double d2 = std::numeric_limits<double>::infinity ();
      int others = 0;
      for (int n = 0; n < found; ++n)
      {
        if (nn_indices_[n] == self)
          continue;
        if (++others == k_)
        {
          d2 = nn_dists_[n];
          break;
        }
      }
      const double p_keep = keepProbability (d2, radius_, beta, p_floor_);
      keep = (hash (scan.sequence, static_cast<std::uint32_t> (index)) <= p_keep) != negative_;
    }
    if (keep)
      kept.push_back (index);
    else if (removed)
      removed->push_back (index);
  }
}

template <typename PointT> void
arcfilter::TemporalProbabilisticRadiusFilter<PointT>::applyFilter (pcl::Indices &indices)
{
  indices.clear ();
  removed_indices_->clear ();
  released_ = false;
  recycleReleased ();
  released_sequences_.clear ();
  timings_ = Timings ();
  using Clock = std::chrono::steady_clock;
  auto ms = [] (Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double, std::milli> (b - a).count ();
  };
  const auto t_start = Clock::now ();

  // Every call is a scan, empty or not, so sequence numbers follow the caller's scans.
  const std::uint64_t sequence = next_sequence_++;
  const std::size_t n = input_->size ();
  scratch_points_.resize (n);
  scratch_source_.resize (n);
  std::size_t finite = 0;
  for (std::size_t i = 0; i < n; ++i)
  {
    const PointT &p = (*input_)[i];
    if (!detail::isFinitePoint (p))
      continue;
    scratch_points_[finite] = pcl::PointXYZ (p.x, p.y, p.z);
    scratch_source_[finite++] = static_cast<pcl::index_t> (i);
  }
  scratch_points_.resize (finite);
  scratch_source_.resize (finite);

  if (batch_mode_ && batch_released_)
  {
    buffer_.clear ();
    pending_candidates_.clear ();
    pending_sizes_.clear ();
  }
  batch_released_ = false;
  buffer_.push (sequence, scratch_points_, scratch_source_);

  const auto t_pushed = Clock::now ();
  timings_.buffer_update_ms = ms (t_start, t_pushed);

  if (!batch_mode_)
  {
    bool any_points = false;
    for (std::size_t j = 0; j < buffer_.size (); ++j)
      any_points = any_points || !buffer_.points (j).empty ();
    if (!searcher_)
      syncGrids ();
    else if (any_points)
      searcher_->setInputCloud (buffer_.cloud ());
    const auto t_built = Clock::now ();
    timings_.buffer_construction_ms = ms (t_pushed, t_built);
    pcl::Indices *removed = extract_removed_indices_ ? removed_indices_.get () : nullptr;
    if (!any_points)
    {
      if (removed)
        *removed = *indices_;
    }
    else
      judgeScan (buffer_.size () - 1, *indices_, n, indices, removed);
    timings_.search_ms = ms (t_built, Clock::now ());
    released_ = true;
    takeReleased () = indices;
    released_sequences_.push_back (sequence);
    return;
  }

  // Batch mode: the scans wait until the buffer is full, then are judged together.
  pending_candidates_.push_back (*indices_);
  pending_sizes_.push_back (n);
  if (!buffer_.full ())
    return;
  releaseBatch ();
  indices = released_indices_.back ();
  if (extract_removed_indices_)
    *removed_indices_ = last_removed_;
}

template <typename PointT> bool
arcfilter::TemporalProbabilisticRadiusFilter<PointT>::flushBatch ()
{
  released_ = false;
  recycleReleased ();
  released_sequences_.clear ();
  if (!batch_mode_ || batch_released_ || buffer_.empty ())
    return false;
  releaseBatch ();
  return true;
}

template <typename PointT> void
arcfilter::TemporalProbabilisticRadiusFilter<PointT>::releaseBatch ()
{
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now ();
  bool any_points = false;
  for (std::size_t j = 0; j < buffer_.size (); ++j)
    any_points = any_points || !buffer_.points (j).empty ();
  if (!searcher_)
    syncGrids ();
  else if (any_points)
    searcher_->setInputCloud (buffer_.cloud ());
  const auto t1 = Clock::now ();
  timings_.buffer_construction_ms = std::chrono::duration<double, std::milli> (t1 - t0).count ();
  released_ = true;
  while (released_indices_.size () < buffer_.size ())
    takeReleased ();
  released_sequences_.clear ();
  last_removed_.clear ();
  for (std::size_t j = 0; j < buffer_.size (); ++j)
  {
    const bool last = (j + 1 == buffer_.size ());
    pcl::Indices *removed = (last && extract_removed_indices_) ? &last_removed_ : nullptr;
    if (any_points)
      judgeScan (j, pending_candidates_[j], pending_sizes_[j], released_indices_[j], removed);
    else
    {
      released_indices_[j].clear ();
      if (removed)
        *removed = pending_candidates_[j];
    }
    released_sequences_.push_back (buffer_.scan (j).sequence);
  }
  batch_released_ = true;
  timings_.search_ms = std::chrono::duration<double, std::milli> (Clock::now () - t1).count ();
}

#define ARCFILTER_INSTANTIATE_TemporalProbabilisticRadiusFilter(T) \
  template class PCL_EXPORTS arcfilter::TemporalProbabilisticRadiusFilter<T>;
