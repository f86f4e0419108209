#pragma once

#include <cstdint>

#include <Eigen/Core>

#include <arcfilter/filters/ratf/scan_window.h>

namespace arcfilter
{
  namespace ratf
  {
    /** \brief ratf's R11, support in the sensor frame. What is mounted with the sensor (a car's
      * hood and roof rack, a drone's landing gear) returns from the same place of the sensor
      * frame scan after scan while it moves through the world, so no world voxel holds it long
      * enough to confirm. The store holds the lone returns of the last W scans, in the sensor
      * frame and in the world, sorted by their sensor-frame x.
      */
    class MountStore
    {
      public:
        /** \brief Whether a lone return of a scan at least \a P scans before \a scan, and within
          * the last \a window, lies within \a tol of \a qs in the sensor frame and farther than
          * 2 \a tol from \a qw in the world: the same place of the sensor, after the sensor moved
          * (two returns of one world place each wander by up to tol). */
        bool mounted (const Eigen::Vector3f &qs, const Eigen::Vector3f &qw, double tol, std::uint32_t P,
                      std::uint32_t window, std::uint32_t scan) const;
        /** \brief Start the store of \a scan: the returns of the last \a window scans stay. */
        void begin (std::uint32_t scan, std::uint32_t window) { store_.begin (scan, window); }
        /** \brief Add a lone return of the scan begun, in the sensor frame and in the world. */
        void add (const Eigen::Vector3f &s, const Eigen::Vector3f &w, std::uint32_t scan)
        { store_.add ({s.x (), s.y (), s.z (), w.x (), w.y (), w.z (), scan}); }
        /** \brief Make the returns added since begin() searchable. */
        void commit () { store_.commit (); }
        void clear () { store_.clear (); }

      private:
        struct Point
        {
          float x, y, z;     // sensor frame
          float wx, wy, wz;  // world
          std::uint32_t scan;
        };
        ScanWindow<Point> store_;
    };
  }
}
