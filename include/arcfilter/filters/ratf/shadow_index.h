#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace arcfilter
{
  namespace ratf
  {
    /** \brief ratf's R12, support in a shadow: the returns of one scan that lie in confirmed
      * voxels, in the sensor's spin frame, by azimuth. It finds the returns that the firings at a
      * ray's azimuth gave on the rings beside it, however far nearer they ended.
      */
    class ShadowIndex
    {
      public:
        /** \brief Start a scan of a sensor whose azimuth step is \a azimuth_step (rad). */
        void begin (double azimuth_step);
        /** \brief Say that returns at the azimuth of \a u (spin frame) will be searched for: only
          * returns added at such azimuths are kept (a scan has few points to judge, and a whole
          * scan of returns to search). */
        void want (const Eigen::Vector3f &u);
        /** \brief Add a return, in the spin frame relative to the sensor, if its azimuth is wanted:
          * \a x and \a y first, and z only when it is (most returns of a scan are not). */
        template <typename Z> void
        add (float x, float y, Z &&z)
        {
          const std::uint32_t b = static_cast<std::uint32_t> (bucket (x, y));
          if (wanted_[b])
          {
            pending_.emplace_back (x, y, z ());
            of_.push_back (b);
          }
        }
        /** \brief Make the returns added since begin() searchable. */
        void commit ();

        /** \brief Call visit(v) for the stored returns whose azimuth is within half an azimuth step
          * of \a u's (and for some a little farther: the caller tests the exact bound), until
          * visit returns true; returns whether it did. */
        template <typename Visit> bool
        forEachAtAzimuth (const Eigen::Vector3d &u, Visit &&visit) const
        {
          if (sorted_.empty ())
            return false;
          const std::size_t b = bucket (static_cast<float> (u.x ()), static_cast<float> (u.y ()));
          const std::size_t n = wanted_.size ();  // 3 or more (begin)
          const std::size_t around[3] = {(b + n - 1) % n, b, (b + 1) % n};
          for (std::size_t k = 0; k < 3; ++k)
            for (std::uint32_t i = start_[around[k]]; i < start_[around[k] + 1]; ++i)
              if (visit (sorted_[i]))
                return true;
          return false;
        }

      private:
        // A monotonic stand-in for the azimuth, 4 per turn, with no arcus function: y / (|x| + |y|)
        // per quadrant. Its slope is 1/2 to 1 per rad, so a bucket one azimuth step wide in it is
        // at least one step wide in azimuth.
        static float pseudoAzimuth (float x, float y)
        {
          const float s = std::fabs (x) + std::fabs (y);
          if (!(s > 0.f))
            return 0.f;
          if (y >= 0.f)
            return x >= 0.f ? y / s : 1.f - x / s;
          return x < 0.f ? 2.f - y / s : 3.f + x / s;
        }
        std::size_t bucket (float x, float y) const
        {
          return std::min (wanted_.size () - 1, static_cast<std::size_t> (pseudoAzimuth (x, y) * per_unit_));
        }

        float per_unit_ = 1.f;  // buckets per pseudo-azimuth unit
        std::vector<Eigen::Vector3f> pending_, sorted_;
        std::vector<std::uint32_t> of_, start_, fill_;  // per return its bucket; per bucket its start, its next slot
        std::vector<std::uint8_t> wanted_;              // per bucket
    };
  }
}
