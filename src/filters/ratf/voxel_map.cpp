#include <arcfilter/filters/ratf/voxel_map.h>

#include <algorithm>
#include <optional>

#include <Eigen/Eigenvalues>

namespace arcfilter
{
  namespace ratf
  {
    VoxelMap::Voxel &
    VoxelMap::at (std::uint64_t key)
    {
      if (2 * (count_ + 1) > slots_.size ())
      {
        // Grow and rehash, load factor <= 1/2: linear probing stays short.
        std::vector<Slot> old (std::max<std::size_t> (1024, 2 * slots_.size ()), Slot{kNone, Voxel ()});
        old.swap (slots_);
        const std::size_t mask = slots_.size () - 1;
        for (const auto &s : old)
        {
          if (s.key == kNone)
            continue;
          std::size_t i = hash (s.key) & mask;
          while (slots_[i].key != kNone)
            i = (i + 1) & mask;
          slots_[i] = s;
        }
      }
      const std::size_t mask = slots_.size () - 1;
      for (std::size_t i = hash (key) & mask;; i = (i + 1) & mask)
      {
        Slot &s = slots_[i];
        if (s.key == key)
          return s.v;
        if (s.key == kNone)
        {
          s.key = key;
          ++count_;
          return s.v;
        }
      }
    }

    namespace
    {
      // The principal axes of a voxel's returns, eigenvalues ascending.
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f>
      principalAxes (const VoxelMap::Voxel &v)
      {
        Eigen::Matrix3f c;
        c << v.m2[0], v.m2[1], v.m2[2], v.m2[1], v.m2[3], v.m2[4], v.m2[2], v.m2[4], v.m2[5];
        return Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> (c * (1.f / static_cast<float> (v.n)));
      }

      // The principal axes of a voxel whose returns lie on a line: four or more, within tol across
      // it and beyond tol along it, each by sigmas standard deviations.
      std::optional<Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f>>
      lineAxes (const VoxelMap::Voxel &v, double sigmas, double tol)
      {
        if (v.n < 4)
          return std::nullopt;
        auto es = principalAxes (v);
        const double across = std::sqrt (std::max (0.f, es.eigenvalues ()[1])), along = std::sqrt (std::max (0.f, es.eigenvalues ()[2]));
        if (!(sigmas * across <= tol && sigmas * along > tol))
          return std::nullopt;
        return es;
      }

      // Within sigmas standard deviations + tol of the mean along the two thinnest axes.
      bool
      acrossWithin (const Eigen::Vector3f &p, const VoxelMap::Voxel &v, const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> &es,
                    double sigmas, double tol)
      {
        const Eigen::Vector3f d = es.eigenvectors ().transpose () * (p - Eigen::Vector3f (v.mean[0], v.mean[1], v.mean[2]));
        for (int a = 0; a < 2; ++a)
          if (std::abs (d[a]) > sigmas * std::sqrt (std::max (0.f, es.eigenvalues ()[a])) + tol)
            return false;
        return true;
      }
    }

    bool
    VoxelMap::onShape (const Eigen::Vector3f &p, const Voxel &v, double sigmas, double tol)
    {
      return v.n < 4 || acrossWithin (p, v, principalAxes (v), sigmas, tol);
    }

    bool
    VoxelMap::onLine (const Eigen::Vector3f &p, const Voxel &v, double sigmas, double tol)
    {
      const auto es = lineAxes (v, sigmas, tol);
      return es && acrossWithin (p, v, *es, sigmas, tol);
    }

    bool
    VoxelMap::offLine (const Eigen::Vector3f &p, const Voxel &v, double sigmas, double tol)
    {
      const auto es = lineAxes (v, sigmas, tol);
      return es && !acrossWithin (p, v, *es, sigmas, tol);
    }

    std::size_t
    VoxelMap::confirmed () const
    {
      std::size_t n = 0;
      for (const auto &s : slots_)
        n += s.key != kNone && s.v.confirmed;
      return n;
    }
  }
}
