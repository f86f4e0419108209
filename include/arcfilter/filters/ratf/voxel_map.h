#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include <Eigen/Core>

namespace arcfilter
{
  namespace ratf
  {
    /** \brief Where returns persisted: the voxel map behind ratf's R2 (keep what falls in a
      * confirmed voxel), R3 (confirm a voxel seen tau_persist apart) and R6 (keep what extends
      * confirmed structure). Open addressing with linear probing: a node per voxel and a prime
      * modulo per lookup (std::unordered_map) were a fifth of the filter's time.
      */
    class VoxelMap
    {
      public:
        struct Voxel
        {
          std::uint32_t first = 0, last = 0;  ///< scans of the first and last observation
          bool seen = false;                  ///< first/last are valid
          bool confirmed = false;
          /// Bounding box of the returns observed since `first` (R3 across faces and R6 measure
          /// from it, not from the cell); valid while seen.
          float lo[3] = {0.f, 0.f, 0.f}, hi[3] = {0.f, 0.f, 0.f};
          /// Count, mean and scatter (xx, xy, xz, yy, yz, zz) of the same returns, for R6's shape
          /// test. Welford's update: E[xx] - m m^T in float loses a conductor's millimetre spread
          /// to cancellation over thousands of returns.
          std::uint32_t n = 0;
          float mean[3] = {0.f, 0.f, 0.f}, m2[6] = {0.f, 0.f, 0.f, 0.f, 0.f, 0.f};
        };

        /** \brief The voxel of \a p for voxels of \a size m. */
        static std::array<std::int64_t, 3>
        cellOf (const Eigen::Vector3f &p, double size)
        {
          return {static_cast<std::int64_t> (std::floor (p.x () / size)), static_cast<std::int64_t> (std::floor (p.y () / size)),
                  static_cast<std::int64_t> (std::floor (p.z () / size))};
        }
        /** \brief A voxel's key: 21 bits per axis, 63 in all. */
        static std::uint64_t
        pack (std::int64_t x, std::int64_t y, std::int64_t z)
        {
          const std::int64_t o = 1 << 20;
          return (std::uint64_t ((x + o) & 0x1FFFFF) << 42) | (std::uint64_t ((y + o) & 0x1FFFFF) << 21) |
                 std::uint64_t ((z + o) & 0x1FFFFF);
        }
        static std::uint64_t
        keyOf (const Eigen::Vector3f &p, double size)
        {
          const auto c = cellOf (p, size);
          return pack (c[0], c[1], c[2]);
        }

        /** \brief The voxel of \a key, or null. Never inserts, so pointers stay valid until at(). */
        __attribute__ ((always_inline)) Voxel *
        find (std::uint64_t key)
        {
          return const_cast<Voxel *> (std::as_const (*this).find (key));
        }
        __attribute__ ((always_inline)) const Voxel *
        find (std::uint64_t key) const
        {
          if (slots_.empty ())
            return nullptr;
          const std::size_t mask = slots_.size () - 1;
          for (std::size_t i = hash (key) & mask;; i = (i + 1) & mask)
          {
            const Slot &s = slots_[i];
            if (s.key == key)
              return &s.v;
            if (s.key == kNone)
              return nullptr;
          }
        }
        /** \brief Fetch \a key's slot into the cache: a probe's cache miss was a quarter of the
          * decisions' time, so the decision loop asks for a point's slot a few points ahead. */
        void
        prefetch (std::uint64_t key) const
        {
          if (!slots_.empty ())
            __builtin_prefetch (&slots_[hash (key) & (slots_.size () - 1)]);
        }
        /** \brief The voxel of \a key, inserted fresh if absent. */
        Voxel &at (std::uint64_t key);

        /** \brief Whether one of the voxels within \a cells cells of \a p's (27 for 1) whose cell
          * lies within sqrt(\a d2) of \a p exists and satisfies \a pred. */
        template <typename Pred> bool
        anyNear (const Eigen::Vector3f &p, double size, double d2, Pred pred, std::int64_t cells = 1)
        {
          const auto vi = cellOf (p, size);
          auto gap = [&] (float v, std::int64_t i) {
            const double lo = static_cast<double> (i) * size;
            return axisGap (v, lo, lo + size);
          };
          for (std::int64_t dx = -cells; dx <= cells; ++dx)
            for (std::int64_t dy = -cells; dy <= cells; ++dy)
              for (std::int64_t dz = -cells; dz <= cells; ++dz)
              {
                const double gx = gap (p.x (), vi[0] + dx), gy = gap (p.y (), vi[1] + dy), gz = gap (p.z (), vi[2] + dz);
                if (gx * gx + gy * gy + gz * gz > d2)
                  continue;
                const Voxel *v = find (pack (vi[0] + dx, vi[1] + dy, vi[2] + dz));
                if (v && pred (*v))
                  return true;
              }
          return false;
        }

        /** \brief Squared distance from \a p to the box of the returns observed in \a v. */
        static double
        boxDistance2 (const Eigen::Vector3f &p, const Voxel &v)
        {
          double d2 = 0.0;
          for (int a = 0; a < 3; ++a)
          {
            const double g = axisGap (p[a], v.lo[a], v.hi[a]);
            d2 += g * g;
          }
          return d2;
        }

        /** \brief R6's shape test: along the two thinnest principal axes of \a v's returns, \a p
          * lies within \a sigmas standard deviations + \a tol of their mean. The longest axis is
          * free: a wire or an edge goes on past what was seen. True for voxels of fewer than four
          * returns, which are coplanar whatever they hit. */
        static bool onShape (const Eigen::Vector3f &p, const Voxel &v, double sigmas, double tol);
        /** \brief R6 along a wire: \a v's returns lie on a line (four or more, within \a tol across
          * it and beyond \a tol along it, each by \a sigmas standard deviations) and \a p lies on
          * that line within \a sigmas standard deviations + \a tol. */
        static bool onLine (const Eigen::Vector3f &p, const Voxel &v, double sigmas, double tol);
        /** \brief R9's wire test: \a v's returns lie on a line, as onLine() asks, and \a p does
          * not lie on it. */
        static bool offLine (const Eigen::Vector3f &p, const Voxel &v, double sigmas, double tol);

        /** \brief Record a return at \a c seen in \a scan. A voxel not seen for more than \a forget
          * scans (and not confirmed) starts afresh, its box and moments with it. */
        __attribute__ ((always_inline)) static void
        observe (Voxel &v, const float c[3], std::uint32_t scan, std::uint32_t forget, bool confirm)
        {
          if (!v.seen || (!v.confirmed && v.last + forget < scan))
          {
            v.first = scan;
            std::copy (c, c + 3, v.lo);  // a forgotten observation leaves the box too
            std::copy (c, c + 3, v.hi);
            v.n = 0;
            std::fill (v.mean, v.mean + 3, 0.f);
            std::fill (v.m2, v.m2 + 6, 0.f);
          }
          v.seen = true;
          v.last = scan;
          if (confirm)
            v.confirmed = true;
          float before[3], after[3];
          ++v.n;
          for (int a = 0; a < 3; ++a)
          {
            v.lo[a] = std::min (v.lo[a], c[a]);
            v.hi[a] = std::max (v.hi[a], c[a]);
            before[a] = c[a] - v.mean[a];
            v.mean[a] += before[a] / static_cast<float> (v.n);
            after[a] = c[a] - v.mean[a];
          }
          v.m2[0] += before[0] * after[0];
          v.m2[1] += before[0] * after[1];
          v.m2[2] += before[0] * after[2];
          v.m2[3] += before[1] * after[1];
          v.m2[4] += before[1] * after[2];
          v.m2[5] += before[2] * after[2];
        }

        /** \brief Number of confirmed voxels. */
        std::size_t confirmed () const;
        void clear () { slots_.clear (); count_ = 0; }

      private:
        struct Slot
        {
          std::uint64_t key;
          Voxel v;
        };
        static constexpr std::uint64_t kNone = ~std::uint64_t (0);  // pack() uses 63 bits

        // murmur3's 64-bit finaliser: pack() puts z in the low bits, and a table indexed by low
        // bits needs x and y mixed into them.
        static std::size_t
        hash (std::uint64_t k)
        {
          k ^= k >> 33;
          k *= 0xff51afd7ed558ccdull;
          k ^= k >> 33;
          k *= 0xc4ceb9fe1a85ec53ull;
          k ^= k >> 33;
          return static_cast<std::size_t> (k);
        }
        // Distance from c to [lo, hi] along one axis.
        static double axisGap (double c, double lo, double hi) { return c < lo ? lo - c : (c > hi ? c - hi : 0.0); }

        std::vector<Slot> slots_;
        std::size_t count_ = 0;
    };
  }
}
