#pragma once

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_cloud.h>

namespace arcfilter_test
{
  inline std::filesystem::path
  sharedData (const std::string &rel)
  {
    return std::filesystem::path (ARCFILTER_SHARED_DATA_DIR) / rel;
  }

  /** Sorted .pcd files of \a dir; empty when the folder is absent. */
  inline std::vector<std::filesystem::path>
  pcdFiles (const std::filesystem::path &dir)
  {
    std::vector<std::filesystem::path> files;
    std::error_code ec;
    if (!std::filesystem::is_directory (dir, ec))
      return files;
    for (const auto &e : std::filesystem::directory_iterator (dir))
      if (e.path ().extension () == ".pcd")
        files.push_back (e.path ());
    std::sort (files.begin (), files.end ());
    return files;
  }

  /** Sorted .pcd files of a ../shared/data folder; empty when the folder is absent. */
  inline std::vector<std::filesystem::path>
  sharedFrames (const std::string &folder)
  {
    return pcdFiles (sharedData (folder));
  }

  template <typename PointT> typename pcl::PointCloud<PointT>::Ptr
  loadOrDie (const std::filesystem::path &file)
  {
    typename pcl::PointCloud<PointT>::Ptr cloud (new pcl::PointCloud<PointT>);
    EXPECT_EQ (pcl::io::loadPCDFile<PointT> (file.string (), *cloud), 0) << file;
    return cloud;
  }

  /** Triples of points in boxes of side 0.8 r, spaced 4 r apart: a triple may share one octant
    * of a grid cell or straddle octant and cell faces, and its pairs lie on both sides of r. Part
    * of the clusters sit 1e5 m out, and three lone points lie where cell coordinates clamp. */
  template <typename PointT> typename pcl::PointCloud<PointT>::Ptr
  tripleClusters (float r, std::uint32_t seed)
  {
    std::mt19937 rng (seed);
    std::uniform_real_distribution<float> u (-0.4f * r, 0.4f * r);
    typename pcl::PointCloud<PointT>::Ptr cloud (new pcl::PointCloud<PointT>);
    for (int c = 0; c < 1200; ++c)
    {
      const float off = c % 3 == 0 ? 1e5f : 0.f;
      const float cx = off + 4.f * r * static_cast<float> (c % 20), cy = 4.f * r * static_cast<float> ((c / 20) % 10),
                  cz = 4.f * r * static_cast<float> (c / 200);
      for (int i = 0; i < 3; ++i)
      {
        PointT p;
        p.x = cx + u (rng); p.y = cy + u (rng); p.z = cz + u (rng);
        cloud->push_back (p);
      }
    }
    for (float x : {1e10f, 2e10f, 3e10f})
    {
      PointT p;
      p.x = x; p.y = 0.f; p.z = 0.f;
      cloud->push_back (p);
    }
    return cloud;
  }

  /** Uniform random points in a box, with a fixed seed. */
  template <typename PointT> typename pcl::PointCloud<PointT>::Ptr
  randomCloud (std::size_t n, float extent, std::uint32_t seed)
  {
    std::mt19937 rng (seed);
    std::uniform_real_distribution<float> u (0.f, extent);
    std::uniform_real_distribution<float> ui (0.f, 40.f);
    typename pcl::PointCloud<PointT>::Ptr cloud (new pcl::PointCloud<PointT>);
    cloud->resize (n);
    for (auto &p : *cloud)
    {
      p.x = u (rng);
      p.y = u (rng);
      p.z = u (rng);
      if constexpr (pcl::traits::has_intensity_v<PointT>)
        p.intensity = ui (rng);
    }
    cloud->width = static_cast<std::uint32_t> (n);
    cloud->height = 1;
    cloud->is_dense = true;
    return cloud;
  }

  /** Squared distance the way FLANN's L2 computes it: float, x then y then z. */
  template <typename A, typename B> inline float
  sqrDist (const A &a, const B &b)
  {
    const float dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
    float d = 0.f;
    d += dx * dx;
    d += dy * dy;
    d += dz * dz;
    return d;
  }
}
