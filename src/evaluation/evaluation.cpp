#include <arcfilter/evaluation/evaluation.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace arcfilter
{
  double
  Confusion::accuracy () const
  {
    const auto n = tp + fn + fp + tn;
    return n ? static_cast<double> (tp + tn) / n : 0.0;
  }

  double Confusion::precision () const { return tp + fp ? static_cast<double> (tp) / (tp + fp) : 0.0; }
  double Confusion::recall () const { return tp + fn ? static_cast<double> (tp) / (tp + fn) : 0.0; }

  double
  Confusion::f1 () const
  {
    const double p = precision (), r = recall ();
    return p + r > 0.0 ? 2.0 * p * r / (p + r) : 0.0;
  }

  std::string
  Confusion::toJson () const
  {
    char buf[400];
    std::snprintf (buf, sizeof buf,
                   "{\"tp\": %llu, \"fn\": %llu, \"fp\": %llu, \"tn\": %llu, \"accuracy\": %.4f, "
                   "\"precision\": %.4f, \"recall\": %.4f, \"f1\": %.4f}",
                   static_cast<unsigned long long> (tp), static_cast<unsigned long long> (fn),
                   static_cast<unsigned long long> (fp), static_cast<unsigned long long> (tn),
                   100.0 * accuracy (), 100.0 * precision (), 100.0 * recall (), 100.0 * f1 ());
    return buf;
  }

  SequenceEvaluator::SequenceEvaluator (double resolution) : resolution_ (resolution)
  {
    if (!(resolution > 0.0) || !std::isfinite (resolution))
      throw std::invalid_argument ("evaluation resolution must be > 0 m");
  }

  std::uint64_t
  SequenceEvaluator::keyOf (float x, float y, float z, bool &ok) const
  {
    const double fx = std::floor (x / resolution_), fy = std::floor (y / resolution_), fz = std::floor (z / resolution_);
    ok = std::abs (fx) < 1e6 && std::abs (fy) < 1e6 && std::abs (fz) < 1e6;
    if (!ok)
      return 0;
    auto u = [] (double v) { return static_cast<std::uint64_t> (static_cast<std::int64_t> (v) + (1 << 20)) & 0x1fffff; };
    return u (fx) | (u (fy) << 21) | (u (fz) << 42);
  }

  Eigen::Vector3d
  SequenceEvaluator::centreOf (std::uint64_t key) const
  {
    auto axis = [&] (int shift) {
      const auto c = static_cast<std::int64_t> ((key >> shift) & 0x1fffff) - (1 << 20);
      return (static_cast<double> (c) + 0.5) * resolution_;
    };
    return Eigen::Vector3d (axis (0), axis (21), axis (42));
  }

  void
  SequenceEvaluator::addScan (const pcl::PointCloud<PointXYZIL> &raw, const pcl::PointCloud<PointXYZIL> &kept)
  {
    // Kept points are byte copies of raw ones: match them as a multiset on (x, y, z, label).
    struct Bits
    {
      std::uint32_t x, y, z, label;
      bool operator== (const Bits &o) const { return x == o.x && y == o.y && z == o.z && label == o.label; }
    };
    struct Hash
    {
      std::size_t operator() (const Bits &b) const
      {
        std::uint64_t h = b.x * 0x9E3779B97F4A7C15ull;
        h ^= (b.y + 0x632BE59BD9B4E019ull) * 0xBF58476D1CE4E5B9ull;
        h ^= (b.z + 0x85EBCA77C2B2AE63ull) * 0x94D049BB133111EBull;
        return static_cast<std::size_t> (h ^ (h >> 29) ^ b.label);
      }
    };
    auto bits = [] (const PointXYZIL &p) {
      Bits b;
      std::memcpy (&b.x, &p.x, 4);
      std::memcpy (&b.y, &p.y, 4);
      std::memcpy (&b.z, &p.z, 4);
      b.label = p.label;
      return b;
    };
    std::unordered_map<Bits, std::uint32_t, Hash> kept_count;
    kept_count.reserve (kept.size ());
    for (const auto &p : kept)
      if (std::isfinite (p.x) && std::isfinite (p.y) && std::isfinite (p.z))
        ++kept_count[bits (p)];

    const Eigen::Vector3f origin = raw.sensor_origin_.head<3> ();
    for (const auto &p : raw)
    {
      if (!(std::isfinite (p.x) && std::isfinite (p.y) && std::isfinite (p.z)))
        continue;
      const bool arc = p.label == LABEL_ARC;
      auto it = kept_count.find (bits (p));
      const bool was_kept = it != kept_count.end () && it->second > 0;
      if (was_kept)
        --it->second;
      if (arc)
        (was_kept ? point_.fn : point_.tp)++;
      else
        (was_kept ? point_.tn : point_.fp)++;
      bool ok;
      const auto key = keyOf (p.x, p.y, p.z, ok);
      if (!ok)
      {
        ++outside_;
        continue;
      }
      Cell &c = cells_[key];
      if (!arc && !c.real)
        c.scans = c.points = 0;  // statistics follow the real points once there is one
      (arc ? c.arc : c.real) = true;
      c.kept = c.kept || was_kept;
      if (arc && c.real)
        continue;  // an arc point in a real voxel: the statistics describe the real points
      const Eigen::Vector3f d = p.getVector3fMap () - origin;
      const float range = d.norm ();
      if (c.points == 0)
      {
        c.first_scan = c.last_scan = scan_index_;
        c.scans = 1;
        c.min_range = c.max_range = range;
      }
      else if (c.last_scan != scan_index_)
      {
        c.last_scan = scan_index_;
        ++c.scans;
      }
      c.min_range = std::min (c.min_range, range);
      c.max_range = std::max (c.max_range, range);
      ++c.points;
    }
    for (const auto &kv : kept_count)
      unmatched_ += kv.second;
    ++scan_index_;
  }

  std::vector<SequenceEvaluator::VoxelError>
  SequenceEvaluator::voxelErrors () const
  {
    std::vector<VoxelError> out;
    for (const auto &kv : cells_)
    {
      const Cell &v = kv.second;
      if (!((v.real && !v.kept) || (!v.real && v.arc && v.kept)))
        continue;
      const Eigen::Vector3d c = centreOf (kv.first);
      out.push_back (VoxelError{v.real, c.x (), c.y (), c.z (), v.scans, v.first_scan, v.last_scan, v.points,
                                v.min_range, v.max_range});
    }
    return out;
  }

  std::uint64_t
  SequenceEvaluator::arcVoxels () const
  {
    std::uint64_t n = 0;
    for (const auto &kv : cells_)
      n += (kv.second.arc && !kv.second.real) ? 1 : 0;
    return n;
  }

  std::uint64_t
  SequenceEvaluator::realVoxels () const
  {
    std::uint64_t n = 0;
    for (const auto &kv : cells_)
      n += kv.second.real ? 1 : 0;
    return n;
  }

  Confusion
  SequenceEvaluator::voxelLevel () const
  {
    Confusion c;
    for (const auto &kv : cells_)
    {
      const Cell &v = kv.second;
      if (v.real)
        (v.kept ? c.tn : c.fp)++;
      else if (v.arc)
        (v.kept ? c.fn : c.tp)++;
    }
    return c;
  }

  Confusion
  SequenceEvaluator::voxelLevel (const octomap::OcTree &map) const
  {
    if (std::abs (map.getResolution () - resolution_) > 1e-9 * resolution_)
      throw std::invalid_argument ("map resolution " + std::to_string (map.getResolution ()) +
                                   " differs from the evaluation resolution " + std::to_string (resolution_));
    Confusion c;
    for (const auto &kv : cells_)
    {
      const Eigen::Vector3d centre = centreOf (kv.first);
      const auto *node = map.search (centre.x (), centre.y (), centre.z ());
      const bool present = node && map.isNodeOccupied (node);
      const Cell &v = kv.second;
      if (v.real)
        (present ? c.tn : c.fp)++;
      else if (v.arc)
        (present ? c.fn : c.tp)++;
    }
    return c;
  }
}
