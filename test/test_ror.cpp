// pcl::RadiusOutlierRemoval<arcfilter::PointXYZIL> is compiled here, as PCL requires for custom types;
// it also exercises arcfilter's header-only path (impl/*.hpp pulled in by PCL_NO_PRECOMPILE).
#define PCL_NO_PRECOMPILE
#include <arcfilter/point_types.h>
#include <arcfilter/filters/ror.h>

#include <limits>

#include <pcl/filters/radius_outlier_removal.h>
#include <pcl/search/kdtree.h>

#include "test_utils.h"

using arcfilter_test::randomCloud;

namespace
{
  template <typename PointT> pcl::Indices
  pclIndices (const typename pcl::PointCloud<PointT>::ConstPtr &cloud, double r, int k, bool negative,
              const pcl::IndicesConstPtr &subset = nullptr)
  {
    pcl::RadiusOutlierRemoval<PointT> ref;
    ref.setInputCloud (cloud);
    if (subset)
      ref.setIndices (subset);
    ref.setRadiusSearch (r);
    ref.setMinNeighborsInRadius (k);
    ref.setNegative (negative);
    pcl::Indices out;
    ref.filter (out);
    return out;
  }

  template <typename PointT> pcl::Indices
  ourIndices (const typename pcl::PointCloud<PointT>::ConstPtr &cloud, double r, int k, bool negative,
              const pcl::IndicesConstPtr &subset = nullptr)
  {
    arcfilter::ROR<PointT> f;
    f.setInputCloud (cloud);
    if (subset)
      f.setIndices (subset);
    f.setRadiusSearch (r);
    f.setMinNeighborsInRadius (k);
    f.setNegative (negative);
    pcl::Indices out;
    f.filter (out);
    return out;
  }
}

TEST (ROR, MatchesPclOnRandomClouds)
{
  for (std::uint32_t seed : {1u, 2u, 3u})
  {
    const auto cloud = randomCloud<pcl::PointXYZ> (3000, 20.f, seed);
    for (double r : {0.5, 1.0, 1.5, 2.5})
      for (int k : {1, 2, 5})
        for (bool negative : {false, true})
        {
          const auto expected = pclIndices<pcl::PointXYZ> (cloud, r, k, negative);
          const auto got = ourIndices<pcl::PointXYZ> (cloud, r, k, negative);
          EXPECT_EQ (got, expected) << "seed " << seed << " r " << r << " K " << k << " neg " << negative;
          // The comparison must not be vacuous: some points go each way.
          if (r == 1.5 && k == 2 && !negative)
          {
            EXPECT_GT (got.size (), 100u);
            EXPECT_LT (got.size (), cloud->size () - 100u);
          }
        }
  }
}

TEST (ROR, MatchesPclWithIndicesSubset)
{
  const auto cloud = randomCloud<pcl::PointXYZI> (2000, 15.f, 7);
  pcl::IndicesPtr subset (new pcl::Indices);
  for (int i = 0; i < 2000; i += 3)
    subset->push_back (i);
  for (bool negative : {false, true})
    EXPECT_EQ ((ourIndices<pcl::PointXYZI> (cloud, 1.2, 2, negative, subset)),
               (pclIndices<pcl::PointXYZI> (cloud, 1.2, 2, negative, subset)));
}

TEST (ROR, MatchesPclOnRealFrames)
{
  const auto kitti = arcfilter_test::sharedFrames ("kitti00");
  const auto wads = arcfilter_test::sharedFrames ("wads36");
  if (kitti.empty () || wads.empty ())
    GTEST_SKIP () << "../shared/data not present";
  const auto k_cloud = arcfilter_test::loadOrDie<pcl::PointXYZ> (kitti.front ());
  const auto w_cloud = arcfilter_test::loadOrDie<arcfilter::PointXYZIL> (wads.front ());
  ASSERT_GT (k_cloud->size (), 100000u);
  ASSERT_GT (w_cloud->size (), 100000u);
  for (double r : {0.3, 1.0})
    for (int k : {2, 4})
      for (bool negative : {false, true})
      {
        const auto ke = pclIndices<pcl::PointXYZ> (k_cloud, r, k, negative);
        EXPECT_EQ ((ourIndices<pcl::PointXYZ> (k_cloud, r, k, negative)), ke) << "kitti r " << r << " K " << k;
        const auto we = pclIndices<arcfilter::PointXYZIL> (w_cloud, r, k, negative);
        EXPECT_EQ ((ourIndices<arcfilter::PointXYZIL> (w_cloud, r, k, negative)), we) << "wads r " << r << " K " << k;
      }
}

TEST (ROR, HandBuiltCase)
{
  // A tight triple (each has 2 others within 0.5 m), a pair, and a lone point.
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud (new pcl::PointCloud<pcl::PointXYZ>);
  cloud->push_back ({0.f, 0.f, 0.f});
  cloud->push_back ({0.3f, 0.f, 0.f});
  cloud->push_back ({0.f, 0.3f, 0.f});
  cloud->push_back ({10.f, 0.f, 0.f});
  cloud->push_back ({10.4f, 0.f, 0.f});
  cloud->push_back ({20.f, 0.f, 0.f});
  arcfilter::ROR<pcl::PointXYZ> f (true);
  f.setInputCloud (cloud);
  f.setRadiusSearch (0.5);
  f.setMinNeighborsInRadius (2);
  pcl::Indices kept;
  f.filter (kept);
  EXPECT_EQ (kept, (pcl::Indices{0, 1, 2}));
  EXPECT_EQ (*f.getRemovedIndices (), (pcl::Indices{3, 4, 5}));
  f.setMinNeighborsInRadius (1);
  f.filter (kept);
  EXPECT_EQ (kept, (pcl::Indices{0, 1, 2, 3, 4}));
  f.setNegative (true);
  f.filter (kept);
  EXPECT_EQ (kept, (pcl::Indices{5}));
  EXPECT_EQ (*f.getRemovedIndices (), (pcl::Indices{0, 1, 2, 3, 4}));
}

TEST (ROR, NonFinitePointsAreNeverKept)
{
  auto cloud = randomCloud<pcl::PointXYZ> (500, 3.f, 11);
  const float nan = std::numeric_limits<float>::quiet_NaN ();
  const float inf = std::numeric_limits<float>::infinity ();
  (*cloud)[10].x = nan;
  (*cloud)[20].y = inf;
  (*cloud)[30].z = -inf;
  cloud->is_dense = false;
  for (bool negative : {false, true})
  {
    arcfilter::ROR<pcl::PointXYZ> f (true);
    f.setInputCloud (cloud);
    f.setRadiusSearch (0.5);
    f.setMinNeighborsInRadius (1);
    f.setNegative (negative);
    pcl::Indices kept;
    f.filter (kept);
    for (int bad : {10, 20, 30})
    {
      EXPECT_EQ (std::count (kept.begin (), kept.end (), bad), 0) << bad << " negative " << negative;
      EXPECT_EQ (std::count (f.getRemovedIndices ()->begin (), f.getRemovedIndices ()->end (), bad), 1);
    }
    EXPECT_EQ (kept.size () + f.getRemovedIndices ()->size (), cloud->size ());
  }
}

TEST (ROR, EmptyInputGivesEmptyOutput)
{
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud (new pcl::PointCloud<pcl::PointXYZ>);
  arcfilter::ROR<pcl::PointXYZ> f (true);
  f.setInputCloud (cloud);
  pcl::PointCloud<pcl::PointXYZ> out;
  f.filter (out);
  EXPECT_TRUE (out.empty ());
  pcl::Indices idx;
  f.filter (idx);
  EXPECT_TRUE (idx.empty ());
  EXPECT_TRUE (f.getRemovedIndices ()->empty ());
}

TEST (ROR, KeepOrganizedAndCloudOutput)
{
  const auto cloud = randomCloud<pcl::PointXYZ> (1000, 10.f, 5);
  arcfilter::ROR<pcl::PointXYZ> f;
  f.setInputCloud (cloud);
  f.setRadiusSearch (0.8);
  f.setMinNeighborsInRadius (2);
  pcl::Indices kept;
  f.filter (kept);
  ASSERT_GT (kept.size (), 0u);
  ASSERT_LT (kept.size (), cloud->size ());

  pcl::PointCloud<pcl::PointXYZ> out;
  f.filter (out);
  ASSERT_EQ (out.size (), kept.size ());
  for (std::size_t i = 0; i < kept.size (); ++i)
    EXPECT_EQ (out[i].x, (*cloud)[kept[i]].x);

  f.setKeepOrganized (true);
  f.filter (out);
  ASSERT_EQ (out.size (), cloud->size ());
  std::size_t finite = 0;
  for (const auto &p : out)
    finite += std::isfinite (p.x) ? 1 : 0;
  EXPECT_EQ (finite, kept.size ());
  EXPECT_FALSE (out.is_dense);
}

TEST (ROR, PluggableSearchMethod)
{
  const auto cloud = randomCloud<pcl::PointXYZ> (1500, 12.f, 9);
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree (new pcl::search::KdTree<pcl::PointXYZ>);
  arcfilter::ROR<pcl::PointXYZ> f;
  f.setSearchMethod (tree);
  f.setInputCloud (cloud);
  f.setRadiusSearch (1.0);
  f.setMinNeighborsInRadius (3);
  pcl::Indices kept;
  f.filter (kept);
  EXPECT_EQ (f.getSearchMethod (), tree);
  EXPECT_EQ (tree->getInputCloud (), cloud);
  EXPECT_EQ (kept, (pclIndices<pcl::PointXYZ> (cloud, 1.0, 3, false)));
}

TEST (ROR, GridPathMatchesPclWithNaNsDuplicatesAndThreads)
{
  auto cloud = randomCloud<pcl::PointXYZ> (6000, 25.f, 21);
  for (std::size_t i = 0; i < cloud->size (); i += 41)
    (*cloud)[i] = (*cloud)[(i * 13 + 5) % cloud->size ()];  // exact duplicates
  for (std::size_t i = 0; i < 200; ++i)                      // a tight cluster
    (*cloud)[3000 + i] = pcl::PointXYZ (5.f + 0.001f * static_cast<float> (i % 7), 5.f, 5.f);
  (*cloud)[17].x = std::numeric_limits<float>::quiet_NaN ();
  (*cloud)[18].y = std::numeric_limits<float>::infinity ();
  cloud->is_dense = false;
  pcl::PointCloud<pcl::PointXYZ>::Ptr finite (new pcl::PointCloud<pcl::PointXYZ>);
  for (const auto &p : *cloud)
    if (std::isfinite (p.x) && std::isfinite (p.y) && std::isfinite (p.z))
      finite->push_back (p);
  for (double r : {0.2, 0.7, 1.5, 3.0})
    for (int k : {0, 1, 2, 6})
      for (bool negative : {false, true})
      {
        // pcl (dense path) on the finite points, ours on the cloud with the bad points.
        arcfilter::ROR<pcl::PointXYZ> tree;
        tree.setSearchMethod (pcl::search::KdTree<pcl::PointXYZ>::Ptr (new pcl::search::KdTree<pcl::PointXYZ> (false)));
        tree.setInputCloud (cloud);
        tree.setRadiusSearch (r);
        tree.setMinNeighborsInRadius (k);
        tree.setNegative (negative);
        pcl::Indices expected;
        tree.filter (expected);
        for (unsigned threads : {1u, 2u})
        {
          arcfilter::ROR<pcl::PointXYZ> f (true);
          f.setInputCloud (cloud);
          f.setRadiusSearch (r);
          f.setMinNeighborsInRadius (k);
          f.setNegative (negative);
          f.setNumberOfThreads (threads);
          pcl::Indices got;
          f.filter (got);
          EXPECT_EQ (got, expected) << "r " << r << " K " << k << " neg " << negative << " threads " << threads;
          EXPECT_EQ (got.size () + f.getRemovedIndices ()->size (), cloud->size ());
        }
        if (k > 0)
        {
          const auto ref = pclIndices<pcl::PointXYZ> (finite, r, k, negative);
          EXPECT_EQ ((ourIndices<pcl::PointXYZ> (finite, r, k, negative)), ref) << "r " << r << " K " << k;
        }
      }
}

TEST (ROR, OctantShortcutExactOnTriplesAndFarCoordinates)
{
  // Three points of one cell octant count as neighbours without a distance test; triples that
  // straddle octant faces, sit far out or where cell coordinates clamp must not.
  for (float r : {0.5f, 1.5f})
  {
    const auto cloud = arcfilter_test::tripleClusters<pcl::PointXYZ> (r, 7);
    for (int k : {1, 2})
    {
      const auto expected = pclIndices<pcl::PointXYZ> (cloud, r, k, false);
      EXPECT_EQ ((ourIndices<pcl::PointXYZ> (cloud, r, k, false)), expected) << "r " << r << " K " << k;
      // Not vacuous: some triples are kept whole, some points removed, the clamped ones among them.
      EXPECT_GT (expected.size (), cloud->size () / 3);
      EXPECT_LE (expected.size (), cloud->size () - (k == 1 ? 3 : 4));
      EXPECT_LT (expected.back (), static_cast<int> (cloud->size ()) - 3);
    }
  }
}

TEST (ROR, GridForEachNearMatchesBruteForce)
{
  // The neighbour visitor of the grid, against all pairs: radii below, at and above the cell
  // size (more layers), one wider than the grid (every cell's box tested), triples far out and
  // where cell coordinates clamp, early stop.
  auto cloud = arcfilter_test::randomCloud<pcl::PointXYZ> (1500, 12.f, 31);
  *cloud += *arcfilter_test::tripleClusters<pcl::PointXYZ> (1.f, 3);
  std::vector<float> xyz;
  for (const auto &p : *cloud)
    xyz.insert (xyz.end (), {p.x, p.y, p.z});
  arcfilter::VoxelGridIndex grid;
  grid.build (xyz.data (), 3, cloud->size (), 1.0);
  std::size_t pairs = 0;
  for (double r : {0.3, 1.0, 2.2, 40.0})
  {
    const float r2 = static_cast<float> (r * r);
    for (std::uint32_t t = 0; t < grid.size (); t += 3)
    {
      const std::uint32_t i = grid.ids ()[t];
      std::vector<std::uint32_t> expected, got;
      for (std::uint32_t j = 0; j < cloud->size (); ++j)
        if (j != i && arcfilter_test::sqrDist ((*cloud)[i], (*cloud)[j]) <= r2)
          expected.push_back (j);
      grid.forEachNear (t, r2, [&] (std::uint32_t pos) { got.push_back (grid.ids ()[pos]); return false; });
      std::sort (got.begin (), got.end ());
      ASSERT_EQ (got, expected) << "r " << r << " point " << i;
      pairs += got.size ();
      if (got.size () >= 2)
      {
        int calls = 0;
        EXPECT_TRUE (grid.forEachNear (t, r2, [&] (std::uint32_t) { return ++calls == 2; }));
        EXPECT_EQ (calls, 2);
      }
    }
  }
  EXPECT_GT (pairs, 1000u);
}
