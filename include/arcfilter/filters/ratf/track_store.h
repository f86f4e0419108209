#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include <arcfilter/filters/ratf/scan_window.h>

namespace arcfilter
{
  namespace ratf
  {
    /** \brief ratf's R10, support along a track. The sensor moves, so the place where a ring
      * crosses thin static structure (a wire, a lattice member, an edge seen at range) moves
      * smoothly from scan to scan, and that structure's lone returns lie on a track. The store
      * holds the lone returns of the last P scans, sorted by x.
      */
    class TrackStore
    {
      public:
        /** \brief Whether two lone returns of scans a < b among the last \a window before \a scan,
          * within \a reach of \a q but farther than \a tol, predict \a q within \a tol at their own
          * pace, having moved faster than 2 \a tol per scan (two returns of a particle that stays
          * put each wander by up to tol). Where more than kMaxNear candidates lie within reach
          * (snow, spray, foliage) it says no: tracks form there by chance, and the pairs cost
          * their count squared. */
        bool onTrack (const Eigen::Vector3f &q, double tol, std::uint32_t window, std::uint32_t scan, double reach);

        /** \brief Start the store of \a scan: the returns of the last \a window scans stay. */
        void begin (std::uint32_t scan, std::uint32_t window) { track_.begin (scan, window); }
        /** \brief Add a lone return of the scan begun. */
        void add (float x, float y, float z, std::uint32_t scan) { track_.add ({x, y, z, scan}); }
        /** \brief Make the returns added since begin() searchable. */
        void commit () { track_.commit (); }
        void clear () { track_.clear (); }

        static constexpr std::size_t kMaxNear = 128;

      private:
        struct Point
        {
          float x, y, z;
          std::uint32_t scan;
        };
        ScanWindow<Point> track_;
        std::vector<const Point *> near_;     // onTrack's candidates (keeps its allocation)
    };
  }
}
