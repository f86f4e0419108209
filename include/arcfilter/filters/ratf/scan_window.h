#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace arcfilter
{
  namespace ratf
  {
    /** \brief The returns of the last W scans, sorted by x: the store behind R10 and R11. Point
      * needs a float x and a std::uint32_t scan. Each scan's returns are sorted once and merged
      * into the returns kept, so a scan costs its own count's sort and one merge. */
    template <typename Point>
    class ScanWindow
    {
      public:
        /** \brief Start the store of \a scan: the returns of the last \a window scans stay. */
        void begin (std::uint32_t scan, std::uint32_t window)
        {
          next_.clear ();
          for (const auto &t : points_)
            if (t.scan + window > scan)
              next_.push_back (t);
          kept_ = next_.size ();
        }
        /** \brief Add a return of the scan begun. */
        void add (const Point &p) { next_.push_back (p); }
        /** \brief Make the returns added since begin() searchable. */
        void commit ()
        {
          auto byX = [] (const Point &a, const Point &b) { return a.x < b.x; };
          std::sort (next_.begin () + kept_, next_.end (), byX);
          std::inplace_merge (next_.begin (), next_.begin () + kept_, next_.end (), byX);
          points_.swap (next_);
        }
        void clear () { points_.clear (); }
        /** \brief The first return with x >= \a x. */
        typename std::vector<Point>::const_iterator from (float x) const
        {
          return std::lower_bound (points_.begin (), points_.end (), x, [] (const Point &t, float v) { return t.x < v; });
        }
        typename std::vector<Point>::const_iterator end () const { return points_.end (); }

      private:
        std::vector<Point> points_, next_;
        std::size_t kept_ = 0;  // returns of next_ carried over by begin()
    };
  }
}
