#pragma once

#include <cstdint>
#include <deque>
#include <vector>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/types.h>

namespace arcfilter
{
  /** \brief The transient buffer of the last M scans (paper Sec. IV-A).
    *
    * Holds the finite xyz points of up to M scans, oldest first, and a concatenation of all of
    * them for neighbour search. Pushing a scan into a full buffer drops the oldest, so the work
    * and memory per scan are bounded by M, never by the length of the sequence. The
    * concatenation is only made when cloud() is asked for (the pcl search path); the grid path
    * reads each scan's points() directly, so it never copies the older scans again.
    */
  class ScanBuffer
  {
    public:
      /** \brief One buffered scan. */
      struct Scan
      {
        std::uint64_t sequence = 0;      ///< the scan's sequence number
        pcl::Indices source_indices;     ///< input index of each buffered point
        std::size_t offset = 0;          ///< position of the scan's first point in cloud()
      };

      /** \brief Create a buffer holding at most \a capacity scans (>= 1). */
      explicit ScanBuffer (std::size_t capacity = 2);

      /** \brief Change the capacity; drops the oldest scans when shrinking. */
      void setCapacity (std::size_t capacity);
      /** \brief Maximum number of scans held. */
      std::size_t capacity () const { return capacity_; }

      /** \brief Append a scan: \a points are world-frame xyz, \a source_indices their input indices.
        * Both are copied into the storage of the scan that leaves, so a steady stream allocates nothing. */
      void push (std::uint64_t sequence, const std::vector<pcl::PointXYZ, Eigen::aligned_allocator<pcl::PointXYZ> > &points,
                 const pcl::Indices &source_indices);

      /** \brief Remove every scan. */
      void clear ();

      /** \brief Number of scans held. */
      std::size_t size () const { return scans_.size (); }
      /** \brief True when no scan is held. */
      bool empty () const { return scans_.empty (); }
      /** \brief True when size() == capacity(). */
      bool full () const { return scans_.size () >= capacity_; }

      /** \brief The j-th scan, 0 = oldest. */
      const Scan &scan (std::size_t j) const { return scans_[j]; }
      /** \brief The newest scan. */
      const Scan &newest () const { return scans_.back (); }

      /** \brief The j-th scan's points, 0 = oldest (the input order of its source_indices). */
      const std::vector<pcl::PointXYZ, Eigen::aligned_allocator<pcl::PointXYZ> > &points (std::size_t j) const
      {
        return points_[j];
      }

      /** \brief All buffered points, oldest scan first (concatenated on demand). */
      pcl::PointCloud<pcl::PointXYZ>::ConstPtr cloud () const
      {
        if (dirty_)
          rebuild ();
        return cloud_;
      }

    private:
      void rebuild () const;
      void updateOffsets ();

      std::size_t capacity_;
      std::deque<Scan> scans_;
      std::deque<std::vector<pcl::PointXYZ, Eigen::aligned_allocator<pcl::PointXYZ> > > points_;
      pcl::PointCloud<pcl::PointXYZ>::Ptr cloud_;
      mutable bool dirty_ = false;
  };
}
