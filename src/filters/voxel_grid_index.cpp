#include <arcfilter/filters/voxel_grid_index.h>
#include <arcfilter/impl/grow.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstring>
#include <condition_variable>
#include <limits>
#include <mutex>
#include <thread>

namespace arcfilter
{
  namespace
  {
    constexpr std::uint32_t kEmpty = std::numeric_limits<std::uint32_t>::max ();

    inline std::size_t
    hashCell (std::int32_t cx, std::int32_t cy, std::int32_t cz)
    {
      std::uint64_t h = static_cast<std::uint32_t> (cx) * 0x9E3779B97F4A7C15ull;
      h ^= static_cast<std::uint32_t> (cy) * 0xC2B2AE3D27D4EB4Full;
      h ^= static_cast<std::uint32_t> (cz) * 0x165667B19E3779F9ull;
      h ^= h >> 32;
      h ^= h >> 15;
      return static_cast<std::size_t> (h);
    }
  }

  void
  VoxelGridIndex::clear ()
  {
    x_.clear (); y_.clear (); z_.clear (); id_.clear (); oct_.clear (); cells_.clear (); oct_count_.clear ();
    std::fill (table_.begin (), table_.end (), Slot{0, 0, 0, kEmpty});
  }

  std::uint32_t
  VoxelGridIndex::insertCell (std::int32_t cx, std::int32_t cy, std::int32_t cz)
  {
    if (2 * (cells_.size () + 1) > table_.size ())
    {
      // Grow and rehash (load factor <= 1/2).
      table_.assign (std::max<std::size_t> (1024, 2 * table_.size ()), Slot{0, 0, 0, kEmpty});
      mask_ = table_.size () - 1;
      for (std::uint32_t c = 0; c < cells_.size (); ++c)
      {
        std::size_t j = hashCell (cells_[c].cx, cells_[c].cy, cells_[c].cz) & mask_;
        while (table_[j].cell != kEmpty)
          j = (j + 1) & mask_;
        table_[j] = Slot{cells_[c].cx, cells_[c].cy, cells_[c].cz, c};
      }
    }
    std::size_t i = hashCell (cx, cy, cz) & mask_;
    for (;;)
    {
      Slot &s = table_[i];
      if (s.cell == kEmpty)
      {
        s = Slot{cx, cy, cz, static_cast<std::uint32_t> (cells_.size ())};
        cells_.push_back (Cell{cx, cy, cz, 0, 0});
        return s.cell;
      }
      if (s.cx == cx && s.cy == cy && s.cz == cz)
        return s.cell;
      i = (i + 1) & mask_;
    }
  }

  const VoxelGridIndex::Cell *
  VoxelGridIndex::find (std::int32_t cx, std::int32_t cy, std::int32_t cz) const
  {
    if (table_.empty ())
      return nullptr;
    std::size_t i = hashCell (cx, cy, cz) & mask_;
    for (;;)
    {
      const Slot &s = table_[i];
      if (s.cell == kEmpty)
        return nullptr;
      if (s.cx == cx && s.cy == cy && s.cz == cz)
        return &cells_[s.cell];
      i = (i + 1) & mask_;
    }
  }

  void
  VoxelGridIndex::build (const float *base, std::size_t stride, std::size_t n, double cell, unsigned threads)
  {
    build (base, stride, nullptr, n, cell, threads);
  }

  namespace
  {
    constexpr std::size_t kPointsPerBuildTask = 4096;
    constexpr std::size_t kCellsPerBuildTask = 64;

    /** The bits of a finite float as an unsigned key with the float's order, so a radix sort of
      * the keys sorts the floats. */
    inline std::uint32_t
    orderedBits (float v)
    {
      std::uint32_t b;
      std::memcpy (&b, &v, sizeof b);
      return (b & 0x80000000u) ? ~b : (b | 0x80000000u);
    }

    struct BuildCtx
    {
      VoxelGridIndex *grid;
      const float *base;
      std::size_t stride;
      const std::uint32_t *ids;
      std::size_t n;
    };
  }

  void
  VoxelGridIndex::coordTask (void *vctx, std::size_t task, unsigned)
  {
    const auto &ctx = *static_cast<const BuildCtx *> (vctx);
    VoxelGridIndex &g = *ctx.grid;
    const std::size_t end = std::min (ctx.n, (task + 1) * kPointsPerBuildTask);
    for (std::size_t k = task * kPointsPerBuildTask; k < end; ++k)
    {
      const float *p = ctx.base + static_cast<std::size_t> (ctx.ids ? ctx.ids[k] : k) * ctx.stride;
      std::int32_t *out = g.coords_.data () + 3 * k;
      for (int a = 0; a < 3; ++a)
        out[a] = g.coord (p[a]);
    }
  }

  void
  VoxelGridIndex::cellTask (void *vctx, std::size_t task, unsigned)
  {
    const auto &ctx = *static_cast<const BuildCtx *> (vctx);
    VoxelGridIndex &g = *ctx.grid;
    const std::size_t c_end = std::min (g.cells_.size (), (task + 1) * kCellsPerBuildTask);
    for (std::size_t ci = task * kCellsPerBuildTask; ci < c_end; ++ci)
    {
      const Cell &c = g.cells_[ci];
      // The octant from u - c, which is exact: the octant boxes tile the cell exactly, so two
      // points of one octant are at most half a cell apart per axis. u - c is outside [0, 1)
      // only where coord() clamped, and such points get no octant.
      const double c0[3] = {static_cast<double> (c.cx), static_cast<double> (c.cy), static_cast<double> (c.cz)};
      std::uint32_t count[kNoOctant + 1] = {};
      for (std::uint32_t t = c.begin; t < c.end; ++t)
      {
        const std::uint32_t k = g.order_[t];
        const std::uint32_t id = ctx.ids ? ctx.ids[k] : k;
        const float *p = ctx.base + static_cast<std::size_t> (id) * ctx.stride;
        g.x_[t] = p[0]; g.y_[t] = p[1]; g.z_[t] = p[2];
        g.id_[t] = id;
        unsigned oct = 0;
        bool inside = true;
        for (int a = 0; a < 3; ++a)
        {
          const double f = static_cast<double> (p[a]) * g.inv_ - c0[a];
          oct |= static_cast<unsigned> (f >= 0.5) << a;
          inside &= (f >= 0.0) & (f < 1.0);
        }
        oct = inside ? oct : kNoOctant;
        g.oct_[t] = static_cast<std::uint8_t> (oct);
        ++count[oct];
      }
      std::copy (count, count + 8, g.oct_count_.begin () + 8 * ci);
    }
  }

  void
  VoxelGridIndex::build (const float *base, std::size_t stride, const std::uint32_t *ids, std::size_t n,
                         double cell, unsigned threads)
  {
    cell_ = cell;
    inv_ = 1.0 / cell;
    cells_.clear ();
    // Keep the table from the previous build (same scene scale), emptied.
    if (table_.empty ())
      table_.assign (1024, Slot{0, 0, 0, kEmpty});
    else
      std::fill (table_.begin (), table_.end (), Slot{0, 0, 0, kEmpty});
    mask_ = table_.size () - 1;

    // The cell coordinates and the per-cell sort run on the workers; only the hash insertion,
    // which hands out cell numbers in first-seen order, is serial, so the layout (and every
    // decision made on it) does not depend on the thread count.
    BuildCtx ctx{this, base, stride, ids, n};
    coords_.resize (3 * n);
    detail::parallelFor ((n + kPointsPerBuildTask - 1) / kPointsPerBuildTask, threads, &coordTask, &ctx);

    cell_of_.resize (n);
    for (std::size_t k = 0; k < n; ++k)
    {
      // Every point through the hash: skipping it when a point repeats the previous cell costs a
      // mispredicted branch whenever a surface straddles a cell face (ground at a cell's z).
      const std::uint32_t c = insertCell (coords_[3 * k], coords_[3 * k + 1], coords_[3 * k + 2]);
      cell_of_[k] = c;
      ++cells_[c].end;
    }
    std::uint32_t offset = 0;
    for (auto &c : cells_)
    {
      const std::uint32_t count = c.end;
      c.begin = offset;
      c.end = offset;
      offset += count;
    }
    // The points go to their cells in (x, k) order, so each cell's run comes out sorted by x: a
    // stable radix sort of the whole scan by x (three 11-bit passes) costs less than sorting
    // every cell, which with metre-size cells was a fifth of the build.
    xkey_.resize (n);
    by_x_.resize (n);
    by_x_tmp_.resize (n);
    for (std::size_t k = 0; k < n; ++k)
    {
      const std::uint32_t id = ids ? ids[k] : static_cast<std::uint32_t> (k);
      xkey_[k] = orderedBits (base[static_cast<std::size_t> (id) * stride]);
      by_x_[k] = static_cast<std::uint32_t> (k);
    }
    for (int shift = 0; shift < 33; shift += 11)
    {
      std::uint32_t count[2049] = {};
      for (std::size_t k = 0; k < n; ++k)
        ++count[((xkey_[by_x_[k]] >> shift) & 2047u) + 1];
      for (int b = 0; b < 2048; ++b)
        count[b + 1] += count[b];
      for (std::size_t k = 0; k < n; ++k)
        by_x_tmp_[count[(xkey_[by_x_[k]] >> shift) & 2047u]++] = by_x_[k];
      by_x_.swap (by_x_tmp_);
    }
    order_.resize (n);
    for (std::size_t j = 0; j < n; ++j)
    {
      const std::uint32_t k = by_x_[j];
      order_[cells_[cell_of_[k]].end++] = k;
    }
    for (auto *v : {&x_, &y_, &z_})
      detail::resizeWithRoom (*v, n);
    detail::resizeWithRoom (id_, n);
    detail::resizeWithRoom (oct_, n);
    detail::resizeWithRoom (oct_count_, 8 * cells_.size ());
    detail::parallelFor ((cells_.size () + kCellsPerBuildTask - 1) / kCellsPerBuildTask, threads, &cellTask, &ctx);
  }

  namespace detail
  {
    // ---------------------------------------------------------------- thread pool
    namespace
    {
      /** Busy-wait for up to about kSpin before sleeping: a scan's parallel phases come a few
        * hundred microseconds apart, and waking a sleeping thread costs about as much as a
        * phase's work on a VLP-16 scan, which is what kept two threads from scaling. */
      constexpr auto kSpin = std::chrono::microseconds (300);

      template <typename Pred> bool
      spinUntil (Pred done)
      {
        const auto until = std::chrono::steady_clock::now () + kSpin;
        for (unsigned i = 1;; ++i)
        {
          if (done ())
            return true;
          if ((i & 255u) == 0 && std::chrono::steady_clock::now () > until)
            return false;
#if defined(__x86_64__) || defined(__i386__)
          __builtin_ia32_pause ();
#endif
        }
      }

      class Pool
      {
        public:
          void
          run (std::size_t n, unsigned threads, void (*fn) (void *, std::size_t, unsigned), void *ctx)
          {
            std::lock_guard<std::mutex> serial (run_mutex_);
            while (workers_.size () + 1 < threads)
            {
              const unsigned id = static_cast<unsigned> (workers_.size () + 1);
              workers_.emplace_back ([this, id] { loop (id); });
            }
            const std::uint64_t job = generation_.load () + 1;
            {
              std::lock_guard<std::mutex> lock (m_);
              fn_ = fn;
              ctx_ = ctx;
              n_ = n;
              participants_ = threads - 1;
              done_.store (0);
              ticket_.store (job << 32, std::memory_order_release);
              generation_.store (job, std::memory_order_release);
            }
            cv_.notify_all ();
            work (0, job, fn, ctx, n);
            // Wait for the tasks, not for the workers: a worker that wakes up late finds nothing
            // left to take and costs this call nothing.
            if (spinUntil ([&] { return done_.load (std::memory_order_acquire) == n; }))
              return;
            std::unique_lock<std::mutex> lock (m_);
            done_cv_.wait (lock, [&] { return done_.load () == n; });
          }

        private:
          // Tasks are taken from ticket_ = (job << 32) | next task, so a worker still holding an
          // earlier job's snapshot can never take (or count) a task of a later job.
          void
          work (unsigned id, std::uint64_t job, void (*fn) (void *, std::size_t, unsigned), void *ctx, std::size_t n)
          {
            for (;;)
            {
              std::uint64_t t = ticket_.load (std::memory_order_acquire);
              do
              {
                if ((t >> 32) != job || (t & 0xFFFFFFFFull) >= n)
                  return;
              } while (!ticket_.compare_exchange_weak (t, t + 1, std::memory_order_acq_rel));
              fn (ctx, static_cast<std::size_t> (t & 0xFFFFFFFFull), id);
              if (done_.fetch_add (1, std::memory_order_acq_rel) + 1 == n)
              {
                std::lock_guard<std::mutex> lock (m_);
                done_cv_.notify_one ();
              }
            }
          }

          void
          loop (unsigned id)
          {
            std::uint64_t seen = 0;
            for (;;)
            {
              if (!spinUntil ([&] { return generation_.load (std::memory_order_acquire) != seen; }))
              {
                std::unique_lock<std::mutex> lock (m_);
                cv_.wait (lock, [&] { return generation_.load () != seen; });
              }
              std::uint64_t job;
              void (*fn) (void *, std::size_t, unsigned);
              void *ctx;
              std::size_t n;
              unsigned participants;
              {
                // The job's fields were written under m_ before generation_ moved.
                std::lock_guard<std::mutex> lock (m_);
                seen = job = generation_.load ();
                fn = fn_;
                ctx = ctx_;
                n = n_;
                participants = participants_;
              }
              if (id <= participants)
                work (id, job, fn, ctx, n);
            }
          }

          std::mutex run_mutex_, m_;
          std::condition_variable cv_, done_cv_;
          std::vector<std::thread> workers_;
          std::atomic<std::uint64_t> generation_{0};
          void (*fn_) (void *, std::size_t, unsigned) = nullptr;
          void *ctx_ = nullptr;
          std::size_t n_ = 0;
          unsigned participants_ = 0;
          std::atomic<std::uint64_t> ticket_{0};
          std::atomic<std::size_t> done_{0};
      };

      Pool &
      pool ()
      {
        // Never destroyed: its workers sleep on a condition variable until the process ends.
        static Pool *p = new Pool;
        return *p;
      }
    }

    unsigned
    resolveThreads (unsigned threads)
    {
      if (threads == 0)
        threads = std::max (1u, std::thread::hardware_concurrency ());
      return std::min (threads, 256u);
    }

    void
    parallelFor (std::size_t n, unsigned threads, void (*fn) (void *, std::size_t, unsigned), void *ctx)
    {
      threads = resolveThreads (threads);
      if (threads > n)
        threads = static_cast<unsigned> (std::max<std::size_t> (n, 1));
      if (threads <= 1)
      {
        for (std::size_t t = 0; t < n; ++t)
          fn (ctx, t, 0);
        return;
      }
      pool ().run (n, threads, fn, ctx);
    }

    // ---------------------------------------------------------------- TPRF rule
    void
    TprfRule::configure (double radius, double beta, double p_floor, int k)
    {
      if (radius == radius_ && beta == beta_ && p_floor == p_floor_ && k == k_ && !lo_.empty ())
        return;
      radius_ = radius;
      beta_ = beta;
      p_floor_ = p_floor;
      k_ = k;
      auto keep = [&] (double d2) { return tprfKeepProbability (d2, radius, beta, p_floor); };
      const double r2 = radius * radius;
      const double inf = std::numeric_limits<double>::infinity ();
      p_inf_ = keep (inf);

      // Analytic inverse of the sigmoid, only a starting guess: every bound is then verified
      // (and moved until it holds) with the very function the decisions use.
      auto guess = [&] (double v) {
        if (!(beta > 0.0) || !(v > 0.0) || !(v < 1.0))
          return r2;
        return r2 + beta * beta * std::log ((1.0 - v) / v);
      };
      // c2: p_keep(d2) == p_keep(inf) for every d2 >= c2 (p_keep is non-increasing).
      {
        double g = beta > 0.0 ? (p_floor > 0.0 ? guess (p_floor) : r2 + 710.0 * beta * beta) : r2;
        g = std::max (g, 0.0);
        double t = g * (1.0 + 1e-6) + 1e-9, step = std::max (std::fabs (t) * 1e-6, 1e-9);
        for (int it = 0; it < 2000 && keep (t) != p_inf_; ++it, step *= 2.0)
          t += step;
        c2_ = t;
      }
      // lo(v): some d2 with p_keep(d2) >= v (-1: none, not even d2 = 0).
      auto lowBound = [&] (double v) {
        if (keep (0.0) < v)
          return -1.0;
        if (p_inf_ >= v)
          return inf;
        double g = std::max (guess (v), 0.0), step = std::max (g * 1e-6, 1e-12);
        for (int it = 0; it < 2000; ++it, step *= 2.0)
        {
          if (keep (g) >= v)
            return g;
          g -= step;
          if (g <= 0.0)
            return 0.0;  // keep(0) >= v checked above
        }
        return -1.0;
      };
      // hi(v): some d2 with p_keep(d2) < v (requires v > p_inf).
      auto highBound = [&] (double v) {
        double g = std::max (guess (v), 0.0), step = std::max (g * 1e-6, 1e-12);
        for (int it = 0; it < 2000; ++it, step *= 2.0)
        {
          if (keep (g) < v)
            return g;
          g += step;
        }
        return c2_;
      };
      lo_.assign (kBins, -1.0);
      hi_.assign (kBins, c2_);
      double hcell = 0.0;
      for (int b = 0; b < kBins; ++b)
      {
        const double v_hi = b + 1 == kBins ? 1.0 - 0x1.0p-53 : static_cast<double> (b + 1) / kBins;
        const double v_lo = static_cast<double> (b) / kBins;
        lo_[b] = lowBound (v_hi);
        hi_[b] = (p_inf_ >= v_lo) ? c2_ : std::min (c2_, highBound (v_lo));
        if (b > 0 || kBins == 1)
          hcell = std::max (hcell, hi_[b]);
      }
      if (!(hcell > 0.0))
        hcell = r2;
      cell_ = std::sqrt (hcell) * (1.0 + 1e-5) + 1e-6;
    }

    // ---------------------------------------------------------------- queries
    namespace
    {
      constexpr double kGapEps = 1e-6;        // m: cell-boundary rounding slack
      constexpr double kShrink = 1.0 - 1e-5;  // float distance >= true distance * (1 - 4e-7)

      struct Range
      {
        const float *x, *y, *z;
        const std::uint32_t *id;
        std::uint32_t begin, end;
        std::int8_t ox, oy, oz;
        bool self;  // the query's own grid and cell
        std::uint32_t cursor;  // lower bound of the current query's x (queries come in x order)
        const std::uint32_t *octs;  // the cell's octant counts
      };

      /** A bound on the float squared distance of two points in one octant of a cell: half a
        * cell per axis, with room for the rounding of the octant boxes and of the float sum. */
      inline double
      octantReach2 (double cell)
      {
        return 0.75 * cell * cell * (1.0 + 1e-5);
      }

      /** Points of the query's octant of its cell, summed over the own-cell ranges. */
      inline void
      octantTotals (const std::vector<Range> &ranges, std::size_t n_own, std::uint32_t total[8])
      {
        std::fill (total, total + 8, 0u);
        for (std::size_t ri = 0; ri < n_own; ++ri)
          for (int o = 0; o < 8; ++o)
            total[o] += ranges[ri].octs[o];
      }

      /** True when every grid has the query grid's cells, so cells of equal coordinates coincide. */
      inline bool
      sameCells (const std::vector<const VoxelGridIndex *> &grids, double cell)
      {
        for (const auto *g : grids)
          if (g->cellSize () != cell)
            return false;
        return true;
      }

      /** Per-query lower bounds of squared gaps to the neighbouring cell layers. */
      struct Gaps
      {
        double g[3][3];  // axis, offset + 1
        void
        set (const float q[3], const std::int32_t c[3], double cell)
        {
          for (int a = 0; a < 3; ++a)
          {
            const double lo = std::max (0.0, static_cast<double> (q[a]) - c[a] * cell - kGapEps);
            const double hi = std::max (0.0, (c[a] + 1.0) * cell - static_cast<double> (q[a]) - kGapEps);
            g[a][0] = lo * lo;
            g[a][1] = 0.0;
            g[a][2] = hi * hi;
          }
        }
        double
        lb2 (const Range &r) const
        {
          return (g[0][r.ox + 1] + g[1][r.oy + 1] + g[2][r.oz + 1]) * kShrink;
        }
      };

      /** General lower bound for any layer offset (slow path). */
      double
      gapLb2 (const float q[3], const std::int32_t c[3], const int o[3], double cell)
      {
        double s = 0.0;
        for (int a = 0; a < 3; ++a)
        {
          double g = 0.0;
          if (o[a] > 0)
            g = (static_cast<double> (c[a]) + o[a]) * cell - q[a];
          else if (o[a] < 0)
            g = static_cast<double> (q[a]) - (static_cast<double> (c[a]) + o[a] + 1.0) * cell;
          g = std::max (0.0, g - kGapEps);
          s += g * g;
        }
        return s * kShrink;
      }

      inline float
      sqDist (float qx, float qy, float qz, float px, float py, float pz)
      {
        const float dx = qx - px, dy = qy - py, dz = qz - pz;
        float d = dx * dx;
        d += dy * dy;
        d += dz * dz;
        return d;
      }

      /** The K smallest squared distances seen so far, bounded above by an initial limit. */
      struct KBest
      {
        float *best;
        int k, count = 0;
        double bound, lo;
        bool accepted = false;

        // Returns true when the answer is settled (early accept).
        inline bool
        offer (float d)
        {
          if (!(static_cast<double> (d) <= bound))
            return false;
          if (count < k)
          {
            int i = count++;
            for (; i > 0 && best[i - 1] > d; --i)
              best[i] = best[i - 1];
            best[i] = d;
            if (count < k)
              return false;
          }
          else
          {
            if (!(d < best[k - 1]))
              return false;
            int i = k - 1;
            for (; i > 0 && best[i - 1] > d; --i)
              best[i] = best[i - 1];
            best[i] = d;
          }
          bound = best[k - 1];
          if (bound <= lo)
            accepted = true;
          return accepted;
        }
      };

      /** KBest for K = 2, the paper's default, with both distances in registers. */
      struct KBest2
      {
        float best[2];
        int count = 0;
        double bound, lo;
        bool accepted = false;

        KBest2 (double b, double l) : bound (b), lo (l) {}

        inline bool
        offer (float d)
        {
          if (!(static_cast<double> (d) <= bound))
            return false;
          if (count == 0)
          {
            best[0] = d;
            count = 1;
            return false;
          }
          if (count == 1)
          {
            count = 2;
            if (best[0] > d)
            {
              best[1] = best[0];
              best[0] = d;
            }
            else
              best[1] = d;
          }
          else
          {
            if (!(d < best[1]))
              return false;
            if (best[0] > d)
            {
              best[1] = best[0];
              best[0] = d;
            }
            else
              best[1] = d;
          }
          bound = best[1];
          if (bound <= lo)
            accepted = true;
          return accepted;
        }
      };

      inline std::uint32_t
      lowerBound (const Range &r, float qx)
      {
        return static_cast<std::uint32_t> (std::lower_bound (r.x + r.begin, r.x + r.end, qx) - r.x);
      }

      /** Lower bound for queries arriving in non-decreasing x: a forward-moving cursor. */
      inline std::uint32_t
      advance (Range &r, float qx)
      {
        std::uint32_t c = r.cursor;
        if (r.end - c > 16 && r.x[c + 16] < qx)
          c = static_cast<std::uint32_t> (std::lower_bound (r.x + c + 16, r.x + r.end, qx) - r.x);
        else
          while (c < r.end && r.x[c] < qx)
            ++c;
        r.cursor = c;
        return c;
      }

      /** Scan one x-sorted range outwards from \a pos for the K best; true when settled. In the
        * query's own range \a pos is the query itself, which is skipped by position. */
      template <typename KB> inline bool
      scanRange (const Range &r, std::uint32_t pos, float qx, float qy, float qz, KB &kb)
      {
        const float *x = r.x;
        for (std::uint32_t j = pos + (r.self ? 1u : 0u); j < r.end; ++j)
        {
          const float dx = qx - x[j];
          if (static_cast<double> (dx * dx) > kb.bound)
            break;
          if (kb.offer (sqDist (qx, qy, qz, x[j], r.y[j], r.z[j])))
            return true;
        }
        for (std::uint32_t j = pos; j > r.begin;)
        {
          --j;
          const float dx = qx - x[j];
          if (static_cast<double> (dx * dx) > kb.bound)
            break;
          if (kb.offer (sqDist (qx, qy, qz, x[j], r.y[j], r.z[j])))
            return true;
        }
        return false;
      }

      /** Radius count in one range; true when k reached. */
      inline bool
      countRange (const Range &r, std::uint32_t pos, float qx, float qy, float qz, double r2, int k, int &count)
      {
        const float *x = r.x;
        for (std::uint32_t j = pos + (r.self ? 1u : 0u); j < r.end; ++j)
        {
          const float dx = qx - x[j];
          if (static_cast<double> (dx * dx) > r2)
            break;
          if (!(r2 < static_cast<double> (sqDist (qx, qy, qz, x[j], r.y[j], r.z[j]))) && ++count >= k)
            return true;
        }
        for (std::uint32_t j = pos; j > r.begin;)
        {
          --j;
          const float dx = qx - x[j];
          if (static_cast<double> (dx * dx) > r2)
            break;
          if (!(r2 < static_cast<double> (sqDist (qx, qy, qz, x[j], r.y[j], r.z[j]))) && ++count >= k)
            return true;
        }
        return false;
      }

      Range
      makeRange (const VoxelGridIndex &g, const VoxelGridIndex::Cell &c, int ox, int oy, int oz, bool self)
      {
        return Range{g.x (), g.y (), g.z (), g.ids (), c.begin, c.end, static_cast<std::int8_t> (ox),
                     static_cast<std::int8_t> (oy), static_cast<std::int8_t> (oz), self, c.begin,
                     g.octantCounts (static_cast<std::size_t> (&c - g.cells ().data ()))};
      }

      /** Ranges of the 27 cells around c in every grid, own cell (all grids) first. */
      void
      gatherRanges (const std::vector<const VoxelGridIndex *> &grids, std::size_t query_grid,
                    const std::int32_t c[3], int layers, std::vector<Range> &out,
                    std::vector<std::int8_t> *offsets = nullptr, int part = 0)
      {
        // part 0: all (own cell first), 1: own cell only, 2: append the neighbours only.
        if (part != 2)
        {
          out.clear ();
          for (std::size_t g = 0; g < grids.size (); ++g)
            if (const auto *cell = grids[g]->find (c[0], c[1], c[2]))
              out.push_back (makeRange (*grids[g], *cell, 0, 0, 0, g == query_grid));
        }
        if (part == 1)
          return;
        for (int ox = -layers; ox <= layers; ++ox)
          for (int oy = -layers; oy <= layers; ++oy)
            for (int oz = -layers; oz <= layers; ++oz)
            {
              if (ox == 0 && oy == 0 && oz == 0)
                continue;
              for (std::size_t g = 0; g < grids.size (); ++g)
                if (const auto *cell = grids[g]->find (c[0] + ox, c[1] + oy, c[2] + oz))
                {
                  // Offsets beyond +-1 (slow path) are stored separately.
                  out.push_back (makeRange (*grids[g], *cell, std::clamp (ox, -1, 1), std::clamp (oy, -1, 1),
                                            std::clamp (oz, -1, 1), false));
                  if (offsets)
                  {
                    offsets->push_back (static_cast<std::int8_t> (ox));
                    offsets->push_back (static_cast<std::int8_t> (oy));
                    offsets->push_back (static_cast<std::int8_t> (oz));
                  }
                }
            }
      }

      struct Scratch
      {
        std::vector<Range> ranges, slow_ranges;
        std::vector<std::int8_t> slow_offsets;
        std::vector<float> best;
      };

      Scratch &
      scratch ()
      {
        thread_local Scratch s;
        return s;
      }

      constexpr std::size_t kCellsPerTask = 8;

      /** True when some point of cell \a c is to be decided. */
      inline bool
      anyNeeded (const VoxelGridIndex &g, const VoxelGridIndex::Cell &c, const std::uint8_t *need)
      {
        for (std::uint32_t t = c.begin; t < c.end; ++t)
          if (need[g.ids ()[t]])
            return true;
        return false;
      }

      struct TprfCtx
      {
        const std::vector<const VoxelGridIndex *> *grids;
        std::size_t query_grid;
        const TprfRule *rule;
        std::uint64_t sequence;
        const std::uint8_t *need;
        const std::int32_t *source;
        std::uint8_t *out;  // by position in the grid: each task writes its own contiguous cells
      };

      template <typename KB> KB makeKBest (float *best, int k, double bound, double lo);

      template <> inline KBest
      makeKBest<KBest> (float *best, int k, double bound, double lo)
      {
        return KBest{best, k, 0, bound, lo, false};
      }

      template <> inline KBest2
      makeKBest<KBest2> (float *, int, double bound, double lo)
      {
        return KBest2 (bound, lo);
      }

      template <typename KB> void
      tprfCells (const TprfCtx &ctx, std::size_t task)
      {
        const auto &grids = *ctx.grids;
        const VoxelGridIndex &qg = *grids[ctx.query_grid];
        const TprfRule &rule = *ctx.rule;
        const double cell = qg.cellSize ();
        const double covered = (cell - 1e-6) / (1.0 + 1e-5);
        const double covered2 = covered * covered;
        const int k = rule.k ();
        // Octant shortcut: K others in the query's octant are within octantReach2 of it, which
        // decides "keep" whenever that is within the early-accept bound lo(h).
        const double oct_d2 = octantReach2 (cell);
        const bool octants = sameCells (grids, cell);
        std::uint32_t oct_total[8];
        Scratch &s = scratch ();
        s.best.resize (static_cast<std::size_t> (k));
        const auto &cells = qg.cells ();
        const std::size_t c_end = std::min (cells.size (), (task + 1) * kCellsPerTask);
        for (std::size_t ci = task * kCellsPerTask; ci < c_end; ++ci)
        {
          const auto &qc = cells[ci];
          if (!anyNeeded (qg, qc, ctx.need))
            continue;
          const std::int32_t c[3] = {qc.cx, qc.cy, qc.cz};
          bool gathered = false, neighbours = false, totals = false;
          std::size_t n_own = 0;
          for (std::uint32_t t = qc.begin; t < qc.end; ++t)
          {
            const std::uint32_t id = qg.ids ()[t];
            if (!ctx.need[id])
              continue;
            const double h = tprfHash (ctx.sequence, static_cast<std::uint32_t> (ctx.source[id]));
            if (h <= rule.pInf ())
            {
              ctx.out[t] = 1;
              continue;
            }
            const int bin = std::min (TprfRule::kBins - 1, static_cast<int> (h * TprfRule::kBins));
            const std::uint8_t oct = qg.octants ()[t];
            if (octants && oct != VoxelGridIndex::kNoOctant && rule.lo (bin) >= oct_d2)
            {
              if (!gathered)
              {
                gatherRanges (grids, ctx.query_grid, c, 1, s.ranges, nullptr, 1);
                n_own = s.ranges.size ();
                gathered = true;
              }
              if (!totals)
              {
                octantTotals (s.ranges, n_own, oct_total);
                totals = true;
              }
              if (oct_total[oct] > static_cast<std::uint32_t> (k))  // the query and K others
              {
                ctx.out[t] = 1;
                continue;
              }
            }
            KB kb = makeKBest<KB> (s.best.data (), k, rule.hi (bin), rule.lo (bin));
            const float q[3] = {qg.x ()[t], qg.y ()[t], qg.z ()[t]};
            if (kb.bound <= covered2)
            {
              if (!gathered)
              {
                gatherRanges (grids, ctx.query_grid, c, 1, s.ranges, nullptr, 1);
                n_own = s.ranges.size ();
                gathered = true;
              }
              bool settled = false;
              for (std::size_t ri = 0; ri < n_own && !settled; ++ri)
              {
                auto &r = s.ranges[ri];
                settled = scanRange (r, r.self ? t : advance (r, q[0]), q[0], q[1], q[2], kb);
              }
              if (!settled)
              {
                // The neighbour cells are looked up once per cell, and only when needed.
                if (!neighbours)
                {
                  gatherRanges (grids, ctx.query_grid, c, 1, s.ranges, nullptr, 2);
                  neighbours = true;
                }
                Gaps gaps;
                gaps.set (q, c, cell);
                for (std::size_t ri = n_own; ri < s.ranges.size (); ++ri)
                {
                  auto &r = s.ranges[ri];
                  if (gaps.lb2 (r) > kb.bound)
                    continue;
                  if (scanRange (r, advance (r, q[0]), q[0], q[1], q[2], kb))
                    break;
                }
              }
            }
            else
            {
              // Rare: a bound wider than the cells (p_floor = 0 and h tiny). More layers.
              const int layers = static_cast<int> (std::ceil (std::sqrt (kb.bound) * (1.0 + 1e-5) / cell + 1e-9)) + 1;
              s.slow_offsets.clear ();
              gatherRanges (grids, ctx.query_grid, c, layers, s.slow_ranges, &s.slow_offsets);
              const std::size_t own = s.slow_ranges.size () - s.slow_offsets.size () / 3;
              std::size_t oi = 0;
              for (std::size_t ri = 0; ri < s.slow_ranges.size (); ++ri)
              {
                const auto &r = s.slow_ranges[ri];
                if (ri >= own)
                {
                  const int o[3] = {s.slow_offsets[oi], s.slow_offsets[oi + 1], s.slow_offsets[oi + 2]};
                  oi += 3;
                  if (gapLb2 (q, c, o, cell) > kb.bound)
                    continue;
                }
                if (scanRange (r, r.self ? t : lowerBound (r, q[0]), q[0], q[1], q[2], kb))
                  break;
              }
            }
            bool keep;
            if (kb.accepted)
              keep = true;
            else if (kb.count == k)
              keep = h <= tprfKeepProbability (static_cast<double> (kb.best[k - 1]), rule.radius (), rule.beta (),
                                               rule.pFloor ());
            else
              keep = false;  // d_K^2 > bound, so p_keep < h (h > p_inf here)
            ctx.out[t] = keep ? 1 : 0;
          }
        }
      }

      void
      tprfTask (void *vctx, std::size_t task, unsigned)
      {
        const auto &ctx = *static_cast<const TprfCtx *> (vctx);
        if (ctx.rule->k () == 2)
          tprfCells<KBest2> (ctx, task);
        else
          tprfCells<KBest> (ctx, task);
      }

      struct RadiusCtx
      {
        const VoxelGridIndex *grid;
        const std::vector<const VoxelGridIndex *> *grids;  // {grid}, the form gatherRanges takes
        double radius;
        int k;
        const std::uint8_t *need;
        std::uint8_t *out;
      };

      void
      radiusTask (void *vctx, std::size_t task, unsigned)
      {
        const auto &ctx = *static_cast<const RadiusCtx *> (vctx);
        const VoxelGridIndex &g = *ctx.grid;
        const auto &grids = *ctx.grids;
        const double cell = g.cellSize ();
        const double r2 = ctx.radius * ctx.radius;
        // Octant shortcut as in tprfTask: K others in the query's octant are within r.
        const bool octants = octantReach2 (cell) <= r2;
        std::uint32_t oct_total[8];
        Scratch &s = scratch ();
        const auto &cells = g.cells ();
        const std::size_t c_end = std::min (cells.size (), (task + 1) * kCellsPerTask);
        for (std::size_t ci = task * kCellsPerTask; ci < c_end; ++ci)
        {
          const auto &qc = cells[ci];
          if (!anyNeeded (g, qc, ctx.need))
            continue;
          const std::int32_t c[3] = {qc.cx, qc.cy, qc.cz};
          gatherRanges (grids, 0, c, 1, s.ranges, nullptr, 1);
          const std::size_t n_own = s.ranges.size ();
          if (octants)
            octantTotals (s.ranges, n_own, oct_total);
          bool neighbours = false;
          for (std::uint32_t t = qc.begin; t < qc.end; ++t)
          {
            const std::uint32_t id = g.ids ()[t];
            if (!ctx.need[id])
              continue;
            const std::uint8_t oct = g.octants ()[t];
            if (octants && oct != VoxelGridIndex::kNoOctant && oct_total[oct] > static_cast<std::uint32_t> (ctx.k))
            {
              ctx.out[t] = 1;
              continue;
            }
            const float q[3] = {g.x ()[t], g.y ()[t], g.z ()[t]};
            int count = 0;
            bool done = false;
            for (std::size_t ri = 0; ri < n_own && !done; ++ri)
            {
              auto &r = s.ranges[ri];
              done = countRange (r, r.self ? t : advance (r, q[0]), q[0], q[1], q[2], r2, ctx.k, count);
            }
            if (!done)
            {
              if (!neighbours)
              {
                gatherRanges (grids, 0, c, 1, s.ranges, nullptr, 2);
                neighbours = true;
              }
              Gaps gaps;
              gaps.set (q, c, cell);
              for (std::size_t ri = n_own; ri < s.ranges.size () && !done; ++ri)
              {
                auto &r = s.ranges[ri];
                if (gaps.lb2 (r) > r2)
                  continue;
                done = countRange (r, advance (r, q[0]), q[0], q[1], q[2], r2, ctx.k, count);
              }
            }
            ctx.out[t] = done ? 1 : 0;
          }
        }
      }
    }

    namespace
    {
      std::vector<std::uint8_t> &
      decisionScratch (std::size_t n)
      {
        thread_local std::vector<std::uint8_t> out;
        out.resize (n);
        return out;
      }

      void
      scatterDecisions (const VoxelGridIndex &g, const std::uint8_t *need, const std::vector<std::uint8_t> &out,
                        std::uint8_t *keep)
      {
        const std::uint32_t *ids = g.ids ();
        for (std::size_t t = 0; t < g.size (); ++t)
          if (need[ids[t]])
            keep[ids[t]] = out[t];
      }
    }

    void
    tprfDecide (const std::vector<const VoxelGridIndex *> &grids, std::size_t query_grid, const TprfRule &rule,
                std::uint64_t sequence, const std::uint8_t *need, const std::int32_t *source, std::uint8_t *keep,
                unsigned threads)
    {
      const VoxelGridIndex &g = *grids[query_grid];
      // Decisions land by grid position, not by id: ids of neighbouring cells interleave, and
      // writing keep[id] from two threads made them fight over the same cache lines.
      std::vector<std::uint8_t> &out = decisionScratch (g.size ());
      TprfCtx ctx{&grids, query_grid, &rule, sequence, need, source, out.data ()};
      const std::size_t tasks = (g.cells ().size () + kCellsPerTask - 1) / kCellsPerTask;
      parallelFor (tasks, threads, &tprfTask, &ctx);
      scatterDecisions (g, need, out, keep);
    }

    void
    radiusDecide (const VoxelGridIndex &grid, double radius, int k, const std::uint8_t *need, std::uint8_t *keep,
                  unsigned threads)
    {
      std::vector<std::uint8_t> &out = decisionScratch (grid.size ());
      const std::vector<const VoxelGridIndex *> grids{&grid};
      RadiusCtx ctx{&grid, &grids, radius, k, need, out.data ()};
      const std::size_t tasks = (grid.cells ().size () + kCellsPerTask - 1) / kCellsPerTask;
      parallelFor (tasks, threads, &radiusTask, &ctx);
      scatterDecisions (grid, need, out, keep);
    }
  }
}
