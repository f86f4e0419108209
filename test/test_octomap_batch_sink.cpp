#include <arcfilter/map/octomap_batch_sink.h>

#include <cmath>
#include <filesystem>
#include <random>

#include <gtest/gtest.h>
#include <octomap/AbstractOcTree.h>

using arcfilter::OctoMapBatchSink;
using Cloud = pcl::PointCloud<arcfilter::PointXYZIL>;

namespace
{
  Cloud
  pointsIn (float cx, float cy, float cz, int n, float spread = 0.4f)
  {
    Cloud c;
    for (int i = 0; i < n; ++i)
    {
      const float f = spread * static_cast<float> (i) / static_cast<float> (std::max (1, n - 1)) - spread / 2;
      c.push_back ({cx + f, cy - f, cz + 0.5f * f, 0.f, 0u});
    }
    return c;
  }

  pcl::Indices
  all (const Cloud &c)
  {
    pcl::Indices v (c.size ());
    for (std::size_t i = 0; i < c.size (); ++i)
      v[i] = static_cast<pcl::index_t> (i);
    return v;
  }

  float
  logOdds (const octomap::OcTree &t, double x, double y, double z)
  {
    const auto *n = t.search (x, y, z);
    return n ? n->getLogOdds () : std::numeric_limits<float>::quiet_NaN ();
  }
}

TEST (OctoMapBatchSink, OneUpdatePerVoxelPerBatch)
{
  OctoMapBatchSink sink (1.0, 2);
  const Cloud a = pointsIn (0.5f, 0.5f, 0.5f, 10);  // 10 points in voxel (0,0,0)
  const Cloud b = pointsIn (3.5f, 0.5f, 0.5f, 5);   // 5 in voxel (3,0,0)
  EXPECT_FALSE (sink.addScan (a, all (a), Eigen::Vector3f::Zero ()));
  EXPECT_EQ (sink.pendingScans (), 1u);
  EXPECT_TRUE (sink.addScan (b, all (b), Eigen::Vector3f::Zero ()));
  EXPECT_EQ (sink.pendingScans (), 0u);
  EXPECT_EQ (sink.occupiedUpdates (), 2u);
  const float hit = octomap::logodds (0.7);
  // One hit each, however many points the voxel held.
  EXPECT_FLOAT_EQ (logOdds (sink.tree (), 0.5, 0.5, 0.5), hit);
  EXPECT_FLOAT_EQ (logOdds (sink.tree (), 3.5, 0.5, 0.5), hit);
  EXPECT_EQ (sink.countOccupiedVoxels (), 2u);

  // The point-by-point alternative saturates the voxel instead: the behaviours differ.
  octomap::OcTree per_point (1.0);
  for (const auto &p : a)
    per_point.updateNode (p.x, p.y, p.z, true);
  EXPECT_GT (logOdds (per_point, 0.5, 0.5, 0.5), 3 * hit);

  // The next batch adds one more hit per voxel.
  EXPECT_FALSE (sink.addScan (a, all (a), Eigen::Vector3f::Zero ()));
  sink.flush ();
  EXPECT_FLOAT_EQ (logOdds (sink.tree (), 0.5, 0.5, 0.5), 2 * hit);
  sink.flush ();  // nothing pending: no change
  EXPECT_FLOAT_EQ (logOdds (sink.tree (), 0.5, 0.5, 0.5), 2 * hit);
}

TEST (OctoMapBatchSink, OnlyKeptFiniteInRangePointsEnter)
{
  OctoMapBatchSink sink (1.0, 1);
  Cloud c = pointsIn (0.5f, 0.5f, 0.5f, 3);
  c.push_back ({5.5f, 5.5f, 5.5f, 0.f, 0u});       // not kept
  c.push_back ({1e7f, 0.f, 0.f, 0.f, 0u});         // beyond the octree's +-32768 m at 1 m
  c.push_back ({std::nanf (""), 0.f, 0.f, 0.f, 0u});
  sink.addScan (c, {0, 1, 2, 4, 5}, Eigen::Vector3f::Zero ());
  EXPECT_EQ (sink.outOfRange (), 1u);
  EXPECT_EQ (sink.countOccupiedVoxels (), 1u);
  EXPECT_EQ (sink.tree ().search (5.5, 5.5, 5.5), nullptr);
}

TEST (OctoMapBatchSink, RaycastClearsFreeSpaceAndHonoursMaxRange)
{
  OctoMapBatchSink sink (1.0, 1);
  sink.setRaycast (true);
  sink.setMaxRange (20.0);
  Cloud c;
  c.push_back ({10.5f, 0.5f, 0.5f, 0.f, 0u});
  c.push_back ({0.5f, 50.5f, 0.5f, 0.f, 0u});      // beyond max range: free up to 20 m only
  sink.addScan (c, all (c), Eigen::Vector3f (0.5f, 0.5f, 0.5f));
  EXPECT_GT (logOdds (sink.tree (), 10.5, 0.5, 0.5), 0.f);
  for (double x = 1.5; x < 10; x += 1.0)
    EXPECT_LT (logOdds (sink.tree (), x, 0.5, 0.5), 0.f) << x;
  EXPECT_LT (logOdds (sink.tree (), 0.5, 10.5, 0.5), 0.f);
  EXPECT_EQ (sink.tree ().search (0.5, 50.5, 0.5), nullptr);
  EXPECT_EQ (sink.tree ().search (0.5, 30.5, 0.5), nullptr);
  EXPECT_EQ (sink.countOccupiedVoxels (), 1u);
}

TEST (OctoMapBatchSink, WritesAtomicallyWithoutTouchingTheLiveTree)
{
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path () / ("arcfilter_sink_" + std::to_string (::getpid ()));
  fs::remove_all (dir);
  fs::create_directories (dir);
  OctoMapBatchSink sink (0.5, 1);
  // A full 2x2x2 block (prunable) and one lone voxel.
  Cloud c;
  for (float x : {0.25f, 0.75f})
    for (float y : {0.25f, 0.75f})
      for (float z : {0.25f, 0.75f})
        c.push_back ({x, y, z, 0.f, 0u});
  c.push_back ({5.25f, 0.25f, 0.25f, 0.f, 0u});
  sink.addScan (c, all (c), Eigen::Vector3f::Zero ());
  EXPECT_EQ (sink.countOccupiedVoxels (), 9u);
  const float before = logOdds (sink.tree (), 0.25, 0.25, 0.25);

  sink.write ((dir / "map.bt").string ());
  sink.write ((dir / "map.ot").string ());
  EXPECT_FLOAT_EQ (logOdds (sink.tree (), 0.25, 0.25, 0.25), before);
  std::size_t files = 0;
  for (const auto &e : fs::directory_iterator (dir))
  {
    (void) e;
    ++files;
  }
  EXPECT_EQ (files, 2u);  // no temporaries left

  octomap::OcTree bt (0.1);
  ASSERT_TRUE (bt.readBinary ((dir / "map.bt").string ()));
  EXPECT_DOUBLE_EQ (bt.getResolution (), 0.5);
  std::size_t occ = 0;
  for (auto it = bt.begin_leafs (); it != bt.end_leafs (); ++it)
    if (bt.isNodeOccupied (*it))
      occ += 1u << (3 * (bt.getTreeDepth () - it.getDepth ()));
  EXPECT_EQ (occ, 9u);
  std::unique_ptr<octomap::AbstractOcTree> ot (octomap::AbstractOcTree::read ((dir / "map.ot").string ()));
  ASSERT_TRUE (ot);
  auto *t = dynamic_cast<octomap::OcTree *> (ot.get ());
  ASSERT_TRUE (t);
  EXPECT_FLOAT_EQ (logOdds (*t, 0.25, 0.25, 0.25), before);

  EXPECT_THROW (sink.write ((dir / "nodir" / "map.bt").string ()), std::runtime_error);
  EXPECT_THROW (sink.write (dir.string ()), std::runtime_error);
  fs::remove_all (dir);
}

namespace
{
  // The sink's documented semantics written with plain OctoMap calls, one updateNode per voxel:
  // per batch, the occupied voxels of the kept points, and (raycast) the voxels on the ray from each
  // scan's origin to the first point of each of its voxels, minus the occupied ones.
  class PerVoxelReference
  {
    public:
      PerVoxelReference (double res, bool raycast) : tree (res), raycast_ (raycast) {}

      void
      addScan (const Cloud &c, const Eigen::Vector3f &o)
      {
        for (const auto &p : c)
        {
          octomap::OcTreeKey k;
          if (!tree.coordToKeyChecked (octomap::point3d (p.x, p.y, p.z), k))
            continue;
          occupied.insert (k);
          if (raycast_ && seen.insert (k).second)
          {
            octomap::KeyRay ray;
            if (tree.computeRayKeys (octomap::point3d (o.x (), o.y (), o.z ()), octomap::point3d (p.x, p.y, p.z), ray))
              free.insert (ray.begin (), ray.end ());
          }
        }
      }

      void
      flush ()
      {
        for (const auto &k : free)
          if (!occupied.count (k))
            tree.updateNode (k, false);
        for (const auto &k : occupied)
          tree.updateNode (k, true);
        free.clear ();
        occupied.clear ();
      }

      void newScan () { seen.clear (); }

      octomap::OcTree tree;

    private:
      bool raycast_;
      octomap::KeySet occupied, free, seen;
  };

  // Every node of both trees, in iteration order: same shape (pruning), same keys, same values.
  void
  expectSameTree (const octomap::OcTree &a, const octomap::OcTree &b)
  {
    ASSERT_EQ (a.size (), b.size ());
    auto ia = a.begin_tree (), ib = b.begin_tree ();
    std::size_t nodes = 0;
    for (; ia != a.end_tree () && ib != b.end_tree (); ++ia, ++ib, ++nodes)
    {
      ASSERT_EQ (ia.getDepth (), ib.getDepth ()) << nodes;
      ASSERT_EQ (ia.getKey (), ib.getKey ()) << nodes;
      ASSERT_EQ (ia->getLogOdds (), ib->getLogOdds ()) << nodes;
      ASSERT_EQ (ia.isLeaf (), ib.isLeaf ()) << nodes;
    }
    EXPECT_TRUE (ia == a.end_tree () && ib == b.end_tree ());
    EXPECT_EQ (nodes, a.size ());
  }
}

TEST (OctoMapBatchSink, OnePassLeavesTheTreeOfOneUpdateNodePerVoxel)
{
  // Dense blocks (they saturate and prune), sparse scatter, points on voxel faces, a moving origin,
  // many batches; with and without ray casting.
  for (const bool raycast : {false, true})
  {
    SCOPED_TRACE (raycast ? "raycast" : "occupied only");
    const double res = 0.5;
    OctoMapBatchSink sink (res, 2);
    sink.setRaycast (raycast);
    PerVoxelReference ref (res, raycast);
    std::mt19937 rng (3);
    std::uniform_real_distribution<float> u (-20.f, 20.f), cell (0.f, 1.f);
    for (int s = 0; s < 40; ++s)
    {
      Cloud c;
      for (int x = 0; x < 8; ++x)  // a 4 m block seen every scan, filled on half the scans
        for (int y = 0; y < 8; ++y)
          for (int z = 0; z < (s % 2 ? 8 : 4); ++z)
            c.push_back ({4.f + 0.5f * x + 0.5f * cell (rng), 0.5f * y + 0.5f * cell (rng), 0.5f * z, 0.f, 0u});
      for (int i = 0; i < 300; ++i)
        c.push_back ({u (rng), u (rng), 0.25f * u (rng), 0.f, 0u});
      if (s > 10 && s < 20)  // then gone: ray casting clears part of it
        for (int i = 0; i < 50; ++i)
          c.push_back ({-8.f + 0.1f * i, -8.f, 2.f, 0.f, 0u});
      const Eigen::Vector3f o (0.3f * s - 6.f, 1.f, 3.f);
      ref.newScan ();
      ref.addScan (c, o);
      if (sink.addScan (c, all (c), o))
        ref.flush ();
    }
    sink.flush ();
    ref.flush ();
    expectSameTree (sink.tree (), ref.tree);
    EXPECT_GT (sink.tree ().size (), 1000u);
  }
}
