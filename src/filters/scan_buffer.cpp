#include <arcfilter/filters/scan_buffer.h>

#include <stdexcept>

namespace arcfilter
{
  ScanBuffer::ScanBuffer (std::size_t capacity)
    : capacity_ (0), cloud_ (new pcl::PointCloud<pcl::PointXYZ>)
  {
    setCapacity (capacity);
  }

  void
  ScanBuffer::setCapacity (std::size_t capacity)
  {
    if (capacity < 1)
      throw std::invalid_argument ("ScanBuffer: the buffer must hold at least one scan");
    capacity_ = capacity;
    bool dropped = false;
    while (scans_.size () > capacity_)
    {
      scans_.pop_front ();
      points_.pop_front ();
      dropped = true;
    }
    if (dropped)
    {
      updateOffsets ();
      dirty_ = true;
    }
  }

  void
  ScanBuffer::push (std::uint64_t sequence,
                    const std::vector<pcl::PointXYZ, Eigen::aligned_allocator<pcl::PointXYZ> > &points,
                    const pcl::Indices &source_indices)
  {
    if (source_indices.size () != points.size ())
      throw std::invalid_argument ("ScanBuffer::push: one source index per point is required");
    if (full ())
    {
      // Reuse the storage of the scan that leaves, so a steady stream does not reallocate.
      Scan old = std::move (scans_.front ());
      auto old_points = std::move (points_.front ());
      scans_.pop_front ();
      points_.pop_front ();
      old.sequence = sequence;
      old.source_indices.assign (source_indices.begin (), source_indices.end ());
      old_points.assign (points.begin (), points.end ());
      scans_.push_back (std::move (old));
      points_.push_back (std::move (old_points));
    }
    else
    {
      Scan s;
      s.sequence = sequence;
      s.source_indices = source_indices;
      scans_.push_back (std::move (s));
      points_.push_back (points);
    }
    updateOffsets ();
    dirty_ = true;
  }

  void
  ScanBuffer::clear ()
  {
    scans_.clear ();
    points_.clear ();
    cloud_->clear ();
    dirty_ = false;
  }

  void
  ScanBuffer::updateOffsets ()
  {
    std::size_t offset = 0;
    for (std::size_t j = 0; j < scans_.size (); ++j)
    {
      scans_[j].offset = offset;
      offset += points_[j].size ();
    }
  }

  void
  ScanBuffer::rebuild () const
  {
    std::size_t total = 0;
    for (const auto &p : points_)
      total += p.size ();
    cloud_->resize (total);
    std::size_t offset = 0;
    for (std::size_t j = 0; j < scans_.size (); ++j)
    {
      std::copy (points_[j].begin (), points_[j].end (), cloud_->begin () + offset);
      offset += points_[j].size ();
    }
    cloud_->width = static_cast<std::uint32_t> (total);
    cloud_->height = 1;
    cloud_->is_dense = true;
    dirty_ = false;
  }
}
