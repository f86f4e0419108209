#include <arcfilter/point_types.h>
#include <arcfilter/filters/temporal_probabilistic_radius_filter.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <random>
#include <stdexcept>
#include <pcl/search/kdtree.h>

#include "test_utils.h"

using TPRF = arcfilter::TemporalProbabilisticRadiusFilter<pcl::PointXYZ>;
using Cloud = pcl::PointCloud<pcl::PointXYZ>;

namespace
{
  // SplitMix64 (Steele, Lea, Flood 2014), written here independently of the library.
  std::uint64_t
  splitmix (std::uint64_t x)
  {
    x += 0x9E3779B97F4A7C15ull;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
  }

  double
  refHash (std::uint64_t seq, std::uint32_t i)
  {
    return static_cast<double> (splitmix ((seq << 32) ^ i) >> 11) / 9007199254740992.0;
  }

  /** The paper's rule, brute force: every pair of buffered points is compared. */
  struct BruteForce
  {
    std::size_t m;
    int k;
    double r, beta, p_floor;
    bool negative = false;
    struct Pt { pcl::PointXYZ p; int src; };
    std::deque<std::vector<Pt> > scans;
    std::deque<std::uint64_t> seqs;
    std::uint64_t next = 0;

    bool
    decide (std::size_t j, int src) const
    {
      const Pt *self = nullptr;
      for (const auto &q : scans[j])
        if (q.src == src)
          self = &q;
      if (!self)
        return false;  // non-finite: never kept
      std::vector<float> d;
      for (std::size_t s = 0; s < scans.size (); ++s)
        for (const auto &q : scans[s])
          if (!(s == j && q.src == src))
            d.push_back (arcfilter_test::sqrDist (self->p, q.p));
      std::sort (d.begin (), d.end ());
      const double d2 = d.size () >= static_cast<std::size_t> (k) ? d[k - 1] : std::numeric_limits<double>::infinity ();
      const double sig = beta > 0 ? 1.0 / (1.0 + std::exp (-(r * r - d2) / (beta * beta))) : (r * r > d2 ? 1.0 : 0.0);
      const double p = std::max (p_floor, sig);
      return (refHash (seqs[j], static_cast<std::uint32_t> (src)) <= p) != negative;
    }

    void
    push (const Cloud &c)
    {
      std::vector<Pt> pts;
      for (std::size_t i = 0; i < c.size (); ++i)
        if (std::isfinite (c[i].x) && std::isfinite (c[i].y) && std::isfinite (c[i].z))
          pts.push_back ({c[i], static_cast<int> (i)});
      scans.push_back (pts);
      seqs.push_back (next++);
      if (scans.size () > m)
      {
        scans.pop_front ();
        seqs.pop_front ();
      }
    }

    pcl::Indices
    streamingScan (const Cloud &c, const pcl::Indices &candidates)
    {
      push (c);
      pcl::Indices kept;
      for (auto i : candidates)
        if (decide (scans.size () - 1, i))
          kept.push_back (i);
      return kept;
    }
  };

  Cloud::Ptr
  jitteredScan (const Cloud &base, float sigma, std::uint32_t seed, std::size_t extra_particles)
  {
    std::mt19937 rng (seed);
    std::normal_distribution<float> n (0.f, sigma);
    std::uniform_real_distribution<float> u (-10.f, 10.f);
    Cloud::Ptr c (new Cloud);
    for (const auto &p : base)
      c->push_back ({p.x + n (rng), p.y + n (rng), p.z + n (rng)});
    for (std::size_t i = 0; i < extra_particles; ++i)
      c->push_back ({u (rng), u (rng), u (rng)});
    return c;
  }
}

TEST (TPRF, KeepProbabilityHandValues)
{
  const double r = 1.5, beta = 0.15 * r;
  // d_K = r: sigmoid 0.5.
  EXPECT_DOUBLE_EQ (TPRF::keepProbability (r * r, r, beta, 0.02), 0.5);
  // Far: the floor.
  EXPECT_DOUBLE_EQ (TPRF::keepProbability (100.0, r, beta, 0.02), 0.02);
  EXPECT_DOUBLE_EQ (TPRF::keepProbability (std::numeric_limits<double>::infinity (), r, beta, 0.02), 0.02);
  // d_K = 1 m: margin 1.25 m^2, beta^2 = 0.050625 -> 1/(1+exp(-24.691...)).
  EXPECT_NEAR (TPRF::keepProbability (1.0, r, beta, 0.02), 1.0 / (1.0 + std::exp (-1.25 / 0.050625)), 1e-15);
  EXPECT_GT (TPRF::keepProbability (1.0, r, beta, 0.02), 0.999999);
  // The paper's worked numbers (Sec. V-B): beta = 0.15 r gives p >= 0.8 at d_K <= 0.984 r and <= 0.2 at d_K >= 1.015 r.
  for (double rr : {0.5, 1.5, 2.5})
  {
    const double b = 0.15 * rr;
    EXPECT_GE (TPRF::keepProbability (std::pow (0.984 * rr, 2), rr, b, 0.02), 0.8);
    // The paper rounds the upper crossing: p = 0.2 exactly at d_K = sqrt(1 + 0.0225 ln 4) r
    // = 1.01548 r, so at 1.015 r p is 0.207 and from 1.0155 r on it is <= 0.2.
    EXPECT_NEAR (TPRF::keepProbability (std::pow (1.015 * rr, 2), rr, b, 0.02), 0.2070, 5e-4);
    EXPECT_LE (TPRF::keepProbability (std::pow (1.0155 * rr, 2), rr, b, 0.02), 0.2);
    EXPECT_LT (TPRF::keepProbability (std::pow (0.99 * rr, 2), rr, b, 0.02), 0.8);
  }
  // beta = 0 is the hard threshold.
  EXPECT_EQ (TPRF::keepProbability (2.0, 1.5, 0.0, 0.0), 1.0);
  EXPECT_EQ (TPRF::keepProbability (2.5, 1.5, 0.0, 0.0), 0.0);
}

TEST (TPRF, HashIsSplitMix64AndUniform)
{
  // SplitMix64 seeded with 0 first yields 0xE220A8397B1DCDAF (the reference generator's output).
  EXPECT_EQ (TPRF::hash (0, 0), static_cast<double> (0xE220A8397B1DCDAFull >> 11) * 0x1.0p-53);
  EXPECT_EQ (TPRF::hash (7, 123), refHash (7, 123));
  std::vector<int> bins (10, 0);
  double sum = 0;
  const int n = 100000;
  for (int i = 0; i < n; ++i)
  {
    const double h = TPRF::hash (static_cast<std::uint64_t> (i % 17), static_cast<std::uint32_t> (i));
    ASSERT_GE (h, 0.0);
    ASSERT_LT (h, 1.0);
    sum += h;
    bins[static_cast<int> (h * 10)]++;
  }
  EXPECT_NEAR (sum / n, 0.5, 0.005);
  double chi2 = 0;
  for (int b : bins)
    chi2 += (b - n / 10.0) * (b - n / 10.0) / (n / 10.0);
  EXPECT_LT (chi2, 27.9);  // 9 dof, p = 0.001
}

TEST (TPRF, PersistentPlaneKeptTransientParticlesRemoved)
{
  // A 20 m x 20 m plane sampled every 0.3 m, seen in every scan; 40 particles per scan, each
  // in one scan only, spread over 20 m (NN distance several metres).
  Cloud plane;
  for (float x = 0.f; x < 20.f; x += 0.3f)
    for (float y = 0.f; y < 20.f; y += 0.3f)
      plane.push_back ({x, y, 0.f});
  TPRF f (true);
  f.setProbabilityFloor (0.0);
  std::mt19937 rng (42);
  std::uniform_real_distribution<float> u (0.f, 20.f);
  std::size_t particles_kept = 0, particles_total = 0, plane_removed = 0, plane_total = 0;
  for (int s = 0; s < 6; ++s)
  {
    Cloud::Ptr scan (new Cloud (plane));
    for (int i = 0; i < 40; ++i)
      scan->push_back ({u (rng), u (rng), 3.f + u (rng)});
    f.setInputCloud (scan);
    pcl::Indices kept;
    f.filter (kept);
    for (auto i : kept)
      (static_cast<std::size_t> (i) >= plane.size () ? particles_kept : plane_total) += 1;
    particles_total += 40;
    plane_removed += f.getRemovedIndices ()->size () - (40 - std::count_if (kept.begin (), kept.end (), [&] (int i) { return static_cast<std::size_t> (i) >= plane.size (); }));
  }
  plane_total += plane_removed;
  EXPECT_EQ (plane_removed, 0u);
  EXPECT_LE (particles_kept, particles_total / 50) << particles_kept << " of " << particles_total;
}

TEST (TPRF, ParticleRepeatedInBothScansStillRemovedAtK2)
{
  // Two scans with the same isolated particle (1 cm apart): at K = 2 its only neighbour is its
  // own earlier return, so d_2 is far; at K = 1 that return suffices.
  Cloud::Ptr a (new Cloud), b (new Cloud);
  a->push_back ({0.f, 0.f, 0.f});
  b->push_back ({0.01f, 0.f, 0.f});
  for (int k : {2, 1})
  {
    TPRF f;
    f.setProbabilityFloor (0.0);
    f.setMinNeighborsInRadius (k);
    pcl::Indices kept;
    f.setInputCloud (a);
    f.filter (kept);
    EXPECT_TRUE (kept.empty ());
    f.setInputCloud (b);
    f.filter (kept);
    EXPECT_EQ (kept.size (), k == 2 ? 0u : 1u) << "K " << k;
  }
}

TEST (TPRF, IdenticalToBruteForceStreaming)
{
  const auto base = arcfilter_test::randomCloud<pcl::PointXYZ> (600, 8.f, 17);
  for (std::size_t m : {1u, 2u, 3u})
    for (int k : {1, 2, 3})
      for (double r : {0.5, 1.5})
        for (bool negative : {false, true})
        {
          TPRF f (true);
          f.setBufferScans (m);
          f.setMinNeighborsInRadius (k);
          f.setRadiusSearch (r);
          f.setNegative (negative);
          BruteForce ref{m, k, r, 0.15 * r, 0.02, negative, {}, {}, 0};
          std::size_t kept_total = 0, judged = 0;
          for (std::uint32_t s = 0; s < 5; ++s)
          {
            auto scan = jitteredScan (*base, 0.05f, 100 + s, 30);
            (*scan)[5].x = std::numeric_limits<float>::quiet_NaN ();
            scan->is_dense = false;
            pcl::IndicesPtr subset (new pcl::Indices);
            for (int i = 0; i < static_cast<int> (scan->size ()); i += (s % 2 ? 2 : 1))
              subset->push_back (i);
            f.setInputCloud (scan);
            f.setIndices (subset);
            pcl::Indices kept;
            f.filter (kept);
            const auto expected = ref.streamingScan (*scan, *subset);
            ASSERT_EQ (kept, expected) << "M " << m << " K " << k << " r " << r << " neg " << negative << " scan " << s;
            EXPECT_EQ (kept.size () + f.getRemovedIndices ()->size (), subset->size ());
            kept_total += kept.size ();
            judged += subset->size ();
          }
          // Not vacuous: both outcomes occur.
          EXPECT_GT (kept_total, 0u);
          EXPECT_LT (kept_total, judged);
        }
}

TEST (TPRF, BatchModeJudgesTheWholeBuffer)
{
  const auto base = arcfilter_test::randomCloud<pcl::PointXYZ> (400, 6.f, 23);
  TPRF f;
  f.setBatchMode (true);
  f.setBufferScans (2);
  BruteForce ref{2, 2, 1.5, 0.225, 0.02, false, {}, {}, 0};
  for (std::uint32_t s = 0; s < 6; ++s)
  {
    auto scan = jitteredScan (*base, 0.3f, 200 + s, 20);
    f.setInputCloud (scan);
    pcl::Indices kept;
    f.filter (kept);
    if (s % 2 == 0)
    {
      EXPECT_FALSE (f.isReleased ());
      EXPECT_TRUE (kept.empty ());
      ref.scans.clear ();
      ref.seqs.clear ();
      ref.push (*scan);
      continue;
    }
    ref.push (*scan);
    ASSERT_TRUE (f.isReleased ());
    ASSERT_EQ (f.getReleasedIndices ().size (), 2u);
    EXPECT_EQ (f.getReleasedSequences (), (std::vector<std::uint64_t>{s - 1u, s}));
    for (std::size_t j = 0; j < 2; ++j)
    {
      pcl::Indices expected;
      for (int i = 0; i < 420; ++i)
        if (ref.decide (j, i))
          expected.push_back (i);
      EXPECT_EQ (f.getReleasedIndices ()[j], expected) << "scan " << s << " part " << j;
    }
    EXPECT_EQ (kept, f.getReleasedIndices ().back ());
  }
}

TEST (TPRF, DeterministicAcrossInstancesAndReset)
{
  const auto base = arcfilter_test::randomCloud<pcl::PointXYZ> (500, 10.f, 31);
  std::vector<Cloud::Ptr> scans;
  for (std::uint32_t s = 0; s < 4; ++s)
    scans.push_back (jitteredScan (*base, 0.5f, 300 + s, 50));
  auto run = [&] (TPRF &f) {
    std::vector<pcl::Indices> out;
    for (const auto &s : scans)
    {
      f.setInputCloud (s);
      pcl::Indices kept;
      f.filter (kept);
      out.push_back (kept);
    }
    return out;
  };
  TPRF a, b;
  const auto ra = run (a);
  EXPECT_EQ (ra, run (b));
  a.reset ();
  EXPECT_EQ (a.getNextSequence (), 0u);
  EXPECT_EQ (ra, run (a));
}

TEST (TPRF, BufferDurationEnforcesEq4To6)
{
  TPRF f;
  f.setBufferDuration (0.2, 10.0);
  EXPECT_EQ (f.getBufferScans (), 2u);
  f.setBufferDuration (0.1, 10.0);
  EXPECT_EQ (f.getBufferScans (), 1u);
  f.setBufferDuration (0.26, 10.0);
  EXPECT_EQ (f.getBufferScans (), 2u);
  f.setBufferDuration (0.5, 10.0, 0.6);
  EXPECT_EQ (f.getBufferScans (), 5u);
  EXPECT_THROW (f.setBufferDuration (0.3, 10.0), std::invalid_argument);   // > tau_n
  EXPECT_THROW (f.setBufferDuration (0.05, 10.0), std::invalid_argument);  // < 0.7 dt
  EXPECT_THROW (f.setBufferDuration (0.2, 0.0), std::invalid_argument);
  EXPECT_THROW (f.setRadiusSearch (-1.0), std::invalid_argument);
  EXPECT_THROW (f.setMinNeighborsInRadius (0), std::invalid_argument);
  EXPECT_THROW (f.setProbabilityFloor (1.5), std::invalid_argument);
  EXPECT_THROW (f.setBeta (-0.1), std::invalid_argument);
  // Default beta follows r.
  f.setRadiusSearch (2.0);
  EXPECT_DOUBLE_EQ (f.getBeta (), 0.3);
  f.setBeta (0.5);
  EXPECT_DOUBLE_EQ (f.getBeta (), 0.5);
}

TEST (TPRF, EmptyScansKeepOrganizedAndOtherPointTypes)
{
  TPRF f (true);
  Cloud::Ptr empty (new Cloud);
  f.setInputCloud (empty);
  Cloud out;
  f.filter (out);
  EXPECT_TRUE (out.empty ());
  EXPECT_EQ (f.getNextSequence (), 1u);

  const auto scan = arcfilter_test::randomCloud<pcl::PointXYZ> (800, 10.f, 41);
  f.setInputCloud (scan);
  pcl::Indices kept;
  f.filter (kept);
  ASSERT_GT (kept.size (), 0u);
  ASSERT_LT (kept.size (), scan->size ());
  f.reset ();
  f.setInputCloud (empty);
  f.filter (out);
  f.setKeepOrganized (true);
  f.setInputCloud (scan);
  f.filter (out);
  ASSERT_EQ (out.size (), scan->size ());
  std::size_t finite = 0;
  for (const auto &p : out)
    finite += std::isfinite (p.x) ? 1 : 0;
  EXPECT_EQ (finite, kept.size ());

  // The labelled type gives the same decisions as xyz alone and carries its fields through.
  pcl::PointCloud<arcfilter::PointXYZIL>::Ptr labelled (new pcl::PointCloud<arcfilter::PointXYZIL>);
  for (const auto &p : *scan)
    labelled->push_back (arcfilter::PointXYZIL (p.x, p.y, p.z, 7.f, 1u));
  arcfilter::TemporalProbabilisticRadiusFilter<arcfilter::PointXYZIL> g;
  g.setInputCloud (labelled);
  pcl::Indices kept_l;
  pcl::PointCloud<arcfilter::PointXYZIL>::Ptr warmup (new pcl::PointCloud<arcfilter::PointXYZIL>);
  g.setInputCloud (warmup);
  g.filter (kept_l);
  g.setInputCloud (labelled);
  g.filter (kept_l);
  EXPECT_EQ (kept_l, kept);
  pcl::PointCloud<arcfilter::PointXYZIL> lout;
  g.reset ();
  g.setInputCloud (warmup);
  g.filter (lout);
  g.setInputCloud (labelled);
  g.filter (lout);
  ASSERT_EQ (lout.size (), kept.size ());
  EXPECT_EQ (lout[0].label, 1u);
  EXPECT_EQ (lout[0].intensity, 7.f);
}

namespace
{
  /** Scans with clusters, sparse particles, NaN points and exact duplicates (within and across scans). */
  std::vector<Cloud::Ptr>
  hardScans (std::size_t scans, std::size_t n, std::uint32_t seed)
  {
    const auto base = arcfilter_test::randomCloud<pcl::PointXYZ> (n, 12.f, seed);
    std::vector<Cloud::Ptr> out;
    for (std::size_t s = 0; s < scans; ++s)
    {
      auto c = jitteredScan (*base, 0.2f, seed * 31u + static_cast<std::uint32_t> (s), n / 10);
      for (std::size_t i = 0; i < c->size (); i += 37)
        (*c)[i] = (*c)[(i * 7 + 3) % c->size ()];  // duplicates
      if (s > 0)
        for (std::size_t i = 1; i < c->size (); i += 53)
          (*c)[i] = (*out.back ())[i];              // the same return as in the previous scan
      (*c)[2].x = std::numeric_limits<float>::quiet_NaN ();
      (*c)[9].z = std::numeric_limits<float>::infinity ();
      c->is_dense = false;
      out.push_back (c);
    }
    return out;
  }

  std::vector<pcl::Indices>
  runTprf (const std::vector<Cloud::Ptr> &scans, std::size_t m, int k, double r, double beta, double p_floor,
           bool negative, bool pcl_tree, unsigned threads, bool batch = false, bool subset = false)
  {
    TPRF f (true);
    f.setBufferScans (m);
    f.setMinNeighborsInRadius (k);
    f.setRadiusSearch (r);
    f.setBeta (beta);
    f.setProbabilityFloor (p_floor);
    f.setNegative (negative);
    f.setBatchMode (batch);
    f.setNumberOfThreads (threads);
    if (pcl_tree)
      f.setSearchMethod (TPRF::Searcher::Ptr (new pcl::search::KdTree<pcl::PointXYZ> (false)));
    std::vector<pcl::Indices> out;
    for (std::size_t s = 0; s < scans.size (); ++s)
    {
      f.setInputCloud (scans[s]);
      if (subset)
      {
        pcl::IndicesPtr idx (new pcl::Indices);
        for (int i = static_cast<int> (s % 3); i < static_cast<int> (scans[s]->size ()); i += 2)
          idx->push_back (i);
        f.setIndices (idx);
      }
      pcl::Indices kept;
      f.filter (kept);
      out.push_back (kept);
      out.push_back (*f.getRemovedIndices ());
      for (const auto &r : f.getReleasedIndices ())
        out.push_back (r);
    }
    return out;
  }
}

TEST (TPRF, GridPathIdenticalToPclKdTreePath)
{
  const auto scans = hardScans (4, 1500, 5);
  std::size_t kept = 0, total = 0;
  for (std::size_t m : {1u, 2u, 3u})
    for (int k : {1, 2, 4})
      for (double r : {0.3, 1.0, 1.5})
        for (double beta_rel : {0.0, 0.15, 0.5})
          for (double p_floor : {0.0, 0.02, 0.3})
            for (bool negative : {false, true})
            {
              const double beta = beta_rel * r;
              const auto expected = runTprf (scans, m, k, r, beta, p_floor, negative, true, 1);
              const auto got = runTprf (scans, m, k, r, beta, p_floor, negative, false, 1);
              ASSERT_EQ (got, expected) << "M " << m << " K " << k << " r " << r << " beta " << beta << " p_floor "
                                        << p_floor << " neg " << negative;
              for (std::size_t s = 0; s < got.size (); s += 3)
              {
                kept += got[s].size ();
                total += got[s].size () + got[s + 1].size ();
              }
            }
  EXPECT_GT (kept, total / 10);
  EXPECT_LT (kept, total - total / 10);
}

TEST (TPRF, GridPathIdenticalInBatchModeWithSubsetsAndThreads)
{
  const auto scans = hardScans (6, 1200, 9);
  for (std::size_t m : {2u, 3u})
    for (double p_floor : {0.0, 0.05})
    {
      const auto expected = runTprf (scans, m, 2, 1.2, 0.18, p_floor, false, true, 1, true, true);
      EXPECT_EQ (runTprf (scans, m, 2, 1.2, 0.18, p_floor, false, false, 1, true, true), expected);
      EXPECT_EQ (runTprf (scans, m, 2, 1.2, 0.18, p_floor, false, false, 2, true, true), expected);
      const auto streaming = runTprf (scans, m, 3, 0.8, 0.12, p_floor, true, true, 1, false, true);
      EXPECT_EQ (runTprf (scans, m, 3, 0.8, 0.12, p_floor, true, false, 2, false, true), streaming);
    }
}

TEST (TPRF, GridPathThreadsGiveIdenticalResults)
{
  const auto scans = hardScans (5, 20000, 13);
  for (unsigned threads : {2u, 3u, 0u})
    EXPECT_EQ (runTprf (scans, 2, 2, 1.5, 0.225, 0.02, false, false, threads),
               runTprf (scans, 2, 2, 1.5, 0.225, 0.02, false, false, 1)) << threads;
}

TEST (TPRF, GridPathIdenticalToPclKdTreeOnKittiFrames)
{
  const auto files = arcfilter_test::sharedFrames ("kitti00");
  if (files.size () < 3)
    GTEST_SKIP () << "../shared/data/kitti00 not present";
  std::vector<Cloud::Ptr> scans;
  for (std::size_t i = 0; i < 3; ++i)
    scans.push_back (arcfilter_test::loadOrDie<pcl::PointXYZ> (files[i]));
  struct P { std::size_t m; int k; double r, beta, p_floor; bool negative; };
  for (const P &p : {P{2, 2, 1.5, 0.225, 0.02, false}, P{2, 3, 0.5, 0.0, 0.0, true}, P{3, 1, 1.0, 0.3, 0.0, false}})
    EXPECT_EQ (runTprf (scans, p.m, p.k, p.r, p.beta, p.p_floor, p.negative, false, 2),
               runTprf (scans, p.m, p.k, p.r, p.beta, p.p_floor, p.negative, true, 1))
        << "M " << p.m << " K " << p.k << " r " << p.r;
}

TEST (TPRF, OctantShortcutExactOnTriplesAndFarCoordinates)
{
  // The grid keeps a point whose cell octant holds K others (in any buffered scan) without a
  // distance test. Triples split over two scans, straddling octant faces, far out and where cell
  // coordinates clamp, against the brute-force rule.
  for (double r : {0.5, 1.5})
  {
    const auto cloud = arcfilter_test::tripleClusters<pcl::PointXYZ> (static_cast<float> (r), 9);
    Cloud::Ptr scans[2] = {Cloud::Ptr (new Cloud), Cloud::Ptr (new Cloud)};
    for (std::size_t i = 0; i < cloud->size (); ++i)
      scans[i % 3 == 2 ? 1 : 0]->push_back ((*cloud)[i]);  // two of a triple in one scan, one in the next
    for (int k : {1, 2})
    {
      TPRF f (true);
      f.setBufferScans (2);
      f.setMinNeighborsInRadius (k);
      f.setRadiusSearch (r);
      BruteForce ref{2, k, r, 0.15 * r, 0.02, false, {}, {}, 0};
      for (int s = 0; s < 4; ++s)
      {
        const Cloud::Ptr &scan = scans[s % 2];
        pcl::IndicesPtr all (new pcl::Indices (scan->size ()));
        for (std::size_t i = 0; i < scan->size (); ++i)
          (*all)[i] = static_cast<int> (i);
        f.setInputCloud (scan);
        f.setIndices (all);
        pcl::Indices kept;
        f.filter (kept);
        const auto expected = ref.streamingScan (*scan, *all);
        ASSERT_EQ (kept, expected) << "r " << r << " K " << k << " scan " << s;
        if (s > 0)  // both scans buffered: whole triples are kept, some points removed
        {
          EXPECT_GT (expected.size (), scan->size () / 3);
          EXPECT_LT (expected.size (), scan->size ());
        }
      }
    }
  }
}
