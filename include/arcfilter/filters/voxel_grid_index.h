#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace arcfilter
{
  namespace detail
  {
    /** Eq. 2 of the paper, p_keep = max(p_floor, 1 / (1 + exp(-(r^2 - d^2) / beta^2))). The one
      * definition used by every search path, so the fast path and the pcl path agree bit for bit. */
    inline double
    tprfKeepProbability (double d2, double radius, double beta, double p_floor)
    {
      const double margin = radius * radius - d2;
      double sigmoid;
      if (beta > 0.0)
        sigmoid = 1.0 / (1.0 + std::exp (-margin / (beta * beta)));
      else
        sigmoid = margin > 0.0 ? 1.0 : (margin == 0.0 ? 0.5 : 0.0);
      return p_floor > sigmoid ? p_floor : sigmoid;
    }

    /** h(s, i) of Eq. 3: SplitMix64's finaliser of (s << 32) XOR i, top 53 bits in [0, 1). */
    inline double
    tprfHash (std::uint64_t sequence, std::uint32_t index)
    {
      std::uint64_t z = ((sequence << 32) ^ static_cast<std::uint64_t> (index)) + 0x9E3779B97F4A7C15ull;
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
      z ^= z >> 31;
      return static_cast<double> (z >> 11) * 0x1.0p-53;
    }
  }

  /** \brief A voxel hash grid over one point set, for exact fixed-radius and bounded K-th
    * neighbour queries (the fast path of ROR, LIOR and TPRF).
    *
    * Points are stored as a structure of arrays sorted by cell (counting sort through an
    * open-addressing hash of the three integer cell coordinates) and, within a cell, by x, so a
    * query scans an x-window around its own x and stops as soon as dx^2 alone exceeds its bound.
    * Squared distances are computed exactly as FLANN's L2_Simple does (float, dx*dx + dy*dy +
    * dz*dz accumulated left to right), and a cell is skipped only when a conservative lower bound
    * of that float distance exceeds the bound, so results are exact, not approximate.
    *
    * Built once per point set and reusable: rebuilding keeps the allocations.
    */
  class VoxelGridIndex
  {
    public:
      struct Cell
      {
        std::int32_t cx, cy, cz;
        std::uint32_t begin, end;  ///< range in the sorted arrays
      };

      /** \brief Index the points base[ids[k] * stride_floats + {0,1,2}] for k < n, cell edge \a cell.
        * The id stored for each point is ids[k]; all points must be finite. */
      void build (const float *base, std::size_t stride_floats, const std::uint32_t *ids, std::size_t n,
                  double cell, unsigned threads = 1);
      /** \brief Same with ids 0..n-1. */
      void build (const float *base, std::size_t stride_floats, std::size_t n, double cell, unsigned threads = 1);

      void clear ();

      double cellSize () const { return cell_; }
      std::size_t size () const { return x_.size (); }
      const std::vector<Cell> &cells () const { return cells_; }
      /** The cell with these coordinates, or nullptr. */
      const Cell *find (std::int32_t cx, std::int32_t cy, std::int32_t cz) const;
      /** Integer cell coordinate of one coordinate value. */
      std::int32_t coord (float v) const
      {
        // floor() without a libm call or branches (no SSE4.1 roundsd in a portable build, and a
        // branch mispredicts on every sign change of a coordinate); exact.
        const double c = std::min (std::max (static_cast<double> (v) * inv_, -1073741824.0), 1073741824.0);
        const auto i = static_cast<std::int32_t> (c);
        return i - static_cast<std::int32_t> (static_cast<double> (i) > c);
      }

      /** Octant of each stored point within its cell (bit a set: upper half along axis a), or
        * kNoOctant for a point whose cell coordinates were clamped. */
      const std::uint8_t *octants () const { return oct_.data (); }
      static constexpr std::uint8_t kNoOctant = 8;
      /** The number of points in each of the 8 octants of cells()[cell_index]. */
      const std::uint32_t *octantCounts (std::size_t cell_index) const { return oct_count_.data () + 8 * cell_index; }

      /** \brief Call visit(j) for every stored point j within squared distance r2 of stored point
        * t, itself excluded, until visit returns true; returns whether it did. Distances are the
        * float ones of the class comment (d2 <= r2 counts), any radius: cells beyond the query's
        * own neighbourhood are searched as far as r2 needs. */
      template <typename Visit> __attribute__ ((always_inline)) bool
      forEachNear (std::uint32_t t, double r2, Visit &&visit) const
      {
        const float q[3] = {x_[t], y_[t], z_[t]};
        const std::int32_t c[3] = {coord (q[0]), coord (q[1]), coord (q[2])};
        double gap[3][2];  // lower bounds of the distance to the cell faces below / above q
        for (int a = 0; a < 3; ++a)
        {
          gap[a][0] = std::max (0.0, static_cast<double> (q[a]) - c[a] * cell_ - 1e-6);
          gap[a][1] = std::max (0.0, (c[a] + 1.0) * cell_ - static_cast<double> (q[a]) - 1e-6);
        }
        auto axisGap = [&] (int a, double o) {  // o: cell offset along axis a
          if (o == 0.0)
            return 0.0;
          const double g = o > 0.0 ? gap[a][1] + (o - 1.0) * cell_ : gap[a][0] + (-o - 1.0) * cell_;
          return g * g;
        };
        auto visitCell = [&] (const Cell &cell) {
          const float *x = x_.data ();
          const std::uint32_t pos = static_cast<std::uint32_t> (std::lower_bound (x + cell.begin, x + cell.end, q[0]) - x);
          auto near = [&] (std::uint32_t j) {
            const float dx = q[0] - x[j], dy = q[1] - y_[j], dz = q[2] - z_[j];
            float d = dx * dx;
            d += dy * dy;
            d += dz * dz;
            return !(r2 < static_cast<double> (d));
          };
          for (std::uint32_t j = pos; j < cell.end; ++j)
          {
            const float dx = q[0] - x[j];
            if (static_cast<double> (dx * dx) > r2)
              break;
            if (j != t && near (j) && visit (j))
              return true;
          }
          for (std::uint32_t j = pos; j > cell.begin;)
          {
            --j;
            const float dx = q[0] - x[j];
            if (static_cast<double> (dx * dx) > r2)
              break;
            if (j != t && near (j) && visit (j))
              return true;
          }
          return false;
        };
        const double span = std::ceil (std::sqrt (r2) * (1.0 + 1e-5) / cell_ + 1e-9);
        if ((2.0 * span + 1.0) * (2.0 * span + 1.0) * (2.0 * span + 1.0) > static_cast<double> (cells_.size ()))
        {
          // A neighbourhood of more cells than the grid has (a radius far above the cell size):
          // test every cell's box instead.
          for (const Cell &cell : cells_)
          {
            const double g2 = axisGap (0, static_cast<double> (cell.cx) - c[0]) +
                              axisGap (1, static_cast<double> (cell.cy) - c[1]) +
                              axisGap (2, static_cast<double> (cell.cz) - c[2]);
            if (g2 * (1.0 - 1e-5) <= r2 && visitCell (cell))
              return true;
          }
          return false;
        }
        const int layers = static_cast<int> (span);
        for (int ox = -layers; ox <= layers; ++ox)
        {
          const double gx = axisGap (0, ox);
          if (gx * (1.0 - 1e-5) > r2)
            continue;
          for (int oy = -layers; oy <= layers; ++oy)
          {
            const double gy = gx + axisGap (1, oy);
            if (gy * (1.0 - 1e-5) > r2)
              continue;
            for (int oz = -layers; oz <= layers; ++oz)
            {
              if ((gy + axisGap (2, oz)) * (1.0 - 1e-5) > r2)
                continue;
              const Cell *cell = find (c[0] + ox, c[1] + oy, c[2] + oz);
              if (cell && visitCell (*cell))
                return true;
            }
          }
        }
        return false;
      }

      const float *x () const { return x_.data (); }
      const float *y () const { return y_.data (); }
      const float *z () const { return z_.data (); }
      const std::uint32_t *ids () const { return id_.data (); }

    private:
      std::uint32_t insertCell (std::int32_t cx, std::int32_t cy, std::int32_t cz);
      static void coordTask (void *ctx, std::size_t task, unsigned worker);
      static void cellTask (void *ctx, std::size_t task, unsigned worker);

      double cell_ = 1.0, inv_ = 1.0;
      std::vector<float> x_, y_, z_;
      std::vector<std::uint32_t> id_;
      std::vector<std::uint8_t> oct_;
      std::vector<Cell> cells_;
      std::vector<std::uint32_t> oct_count_;  // 8 per cell
      struct Slot { std::int32_t cx, cy, cz; std::uint32_t cell; };
      std::vector<Slot> table_;
      std::size_t mask_ = 0;
      // build scratch
      std::vector<std::uint32_t> cell_of_;
      std::vector<std::int32_t> coords_;
      std::vector<std::uint32_t> order_;  // point k, grouped by cell, in x order within each
      std::vector<std::uint32_t> xkey_, by_x_, by_x_tmp_;  // points in x order (radix sort)
  };

  namespace detail
  {
    /** The decision rule of TPRF, with the per-query search bounds precomputed from h. */
    class TprfRule
    {
      public:
        /** Prepare for (r, beta, p_floor, K); cheap when unchanged. */
        void configure (double radius, double beta, double p_floor, int k);
        /** Cell edge for the grids (covers every bound except rare slow-path queries). */
        double cellSize () const { return cell_; }
        double radius () const { return radius_; }
        double beta () const { return beta_; }
        double pFloor () const { return p_floor_; }
        int k () const { return k_; }
        /** p_keep at d = +inf: h <= this is kept whatever the neighbours. */
        double pInf () const { return p_inf_; }
        /** Squared distance beyond which p_keep equals pInf(). */
        double c2 () const { return c2_; }

        static constexpr int kBins = 1024;
        /** Early accept: K others with d2 <= lo(bin) decide "keep". < 0: none. */
        double lo (int bin) const { return lo_[bin]; }
        /** Search bound: fewer than K others with d2 <= hi(bin) decide "remove". */
        double hi (int bin) const { return hi_[bin]; }

      private:
        double radius_ = -1, beta_ = -1, p_floor_ = -1;
        int k_ = 0;
        double p_inf_ = 0, c2_ = 0, cell_ = 1;
        std::vector<double> lo_, hi_;
    };

    /** Bounded K-th neighbour decisions of TPRF for the points of grids[query_grid] whose id
      * has need[id] != 0: keep[id] = (h(sequence, source[id]) <= p_keep(d_K^2)), exactly. The
      * query point itself (same grid, same id) is excluded; every other point of every grid
      * counts. \a threads workers; the result does not depend on it. */
    void tprfDecide (const std::vector<const VoxelGridIndex *> &grids, std::size_t query_grid,
                     const TprfRule &rule, std::uint64_t sequence, const std::uint8_t *need,
                     const std::int32_t *source, std::uint8_t *keep, unsigned threads);

    /** Radius-count decisions (ROR/LIOR): for the points of \a grid whose id has need[id] != 0,
      * keep[id] = (at least k other points of the grid with float d2 <= r^2). */
    void radiusDecide (const VoxelGridIndex &grid, double radius, int k, const std::uint8_t *need,
                       std::uint8_t *keep, unsigned threads);

    /** Run fn(task, worker) for task in [0, n) on up to \a threads workers (the caller is one). */
    void parallelFor (std::size_t n, unsigned threads, void (*fn) (void *, std::size_t, unsigned), void *ctx);

    /** Resolve a thread setting: 0 = hardware concurrency. */
    unsigned resolveThreads (unsigned threads);
  }
}
