#include <arcfilter/map/octomap_batch_sink.h>
#include <arcfilter/impl/file_name.hpp>
#include <arcfilter/impl/mute_stderr.hpp>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <utility>
#include <cstdio>
#include <fcntl.h>
#include <unistd.h>

namespace arcfilter
{
  namespace
  {
    using Clock = std::chrono::steady_clock;
    double
    msSince (Clock::time_point t0)
    {
      return std::chrono::duration<double, std::milli> (Clock::now () - t0).count ();
    }

    std::uint64_t
    pack (const octomap::OcTreeKey &k)
    {
      // z-major packing: sorted order walks the tree in slabs, close keys share tree paths.
      return (static_cast<std::uint64_t> (k[2]) << 32) | (static_cast<std::uint64_t> (k[1]) << 16) | k[0];
    }

    octomap::OcTreeKey
    unpack (std::uint64_t p)
    {
      return octomap::OcTreeKey (static_cast<octomap::key_type> (p), static_cast<octomap::key_type> (p >> 16),
                                 static_cast<octomap::key_type> (p >> 32));
    }

    std::uint64_t
    spread3 (std::uint64_t v)
    {
      // Bit i of a 16-bit key goes to bit 3i.
      v &= 0xFFFF;
      v = (v | (v << 16)) & 0x0000FF0000FFull;
      v = (v | (v << 8)) & 0x00F00F00F00Full;
      v = (v | (v << 4)) & 0x0C30C30C30C3ull;
      v = (v | (v << 2)) & 0x249249249249ull;
      return v;
    }

    std::uint64_t
    compact3 (std::uint64_t v)
    {
      v &= 0x249249249249ull;
      v = (v | (v >> 2)) & 0x0C30C30C30C3ull;
      v = (v | (v >> 4)) & 0x00F00F00F00Full;
      v = (v | (v >> 8)) & 0x0000FF0000FFull;
      v = (v | (v >> 16)) & 0xFFFF;
      return v;
    }

    // An update is one integer: the key's Morton code in OctoMap's child order (bits 3d..3d+2 of
    // the code are computeChildIdx (key, d)) above a free/occupied bit. Sorted updates then list
    // the tree's leaves depth-first and every subtree is a contiguous run.
    std::uint64_t
    update (const octomap::OcTreeKey &k, bool free)
    {
      return ((spread3 (k[0]) | (spread3 (k[1]) << 1) | (spread3 (k[2]) << 2)) << 1) | (free ? 1u : 0u);
    }

    octomap::OcTreeKey
    keyOf (std::uint64_t update)
    {
      const std::uint64_t m = update >> 1;
      return octomap::OcTreeKey (static_cast<octomap::key_type> (compact3 (m)), static_cast<octomap::key_type> (compact3 (m >> 1)),
                                 static_cast<octomap::key_type> (compact3 (m >> 2)));
    }
  }

  OctoMapBatchSink::OctoMapBatchSink (double resolution, std::size_t batch_scans)
    : batch_scans_ (1)
  {
    if (!(resolution > 0.0) || !std::isfinite (resolution))
      throw std::invalid_argument ("octree resolution must be > 0 m");
    tree_.reset (new octomap::OcTree (resolution));
    setBatchScans (batch_scans);
    growTable ();
  }

  void
  OctoMapBatchSink::setProbHitMiss (double hit, double miss)
  {
    if (!(hit > 0.5 && hit < 1.0) || !(miss > 0.0 && miss < 0.5))
      throw std::invalid_argument ("hit probability must be in (0.5, 1) and miss in (0, 0.5)");
    tree_->setProbHit (hit);
    tree_->setProbMiss (miss);
  }

  void
  OctoMapBatchSink::setClampingThresholds (double min, double max)
  {
    if (!(min > 0.0 && min < max && max < 1.0))
      throw std::invalid_argument ("clamping thresholds must satisfy 0 < min < max < 1");
    tree_->setClampingThresMin (min);
    tree_->setClampingThresMax (max);
  }

  void
  OctoMapBatchSink::setBatchScans (std::size_t scans)
  {
    if (scans < 1)
      throw std::invalid_argument ("a batch holds at least one scan");
    batch_scans_ = scans;
  }

  inline std::size_t
  OctoMapBatchSink::find (std::uint64_t key) const
  {
    // Fibonacci hashing: the product's top bits depend on every bit of x, y and z. (Low product
    // bits would ignore z, and a column of voxels would share one probe chain.)
    const std::size_t mask = table_.size () - 1;
    std::size_t i = static_cast<std::size_t> ((key * 0x9E3779B97F4A7C15ull) >> table_shift_);
    while (table_[i].key != key && table_[i].key != kEmpty)
      i = (i + 1) & mask;
    return i;
  }

  inline OctoMapBatchSink::Slot &
  OctoMapBatchSink::slot (std::uint64_t key)
  {
    const std::size_t i = find (key);
    if (table_[i].key == key)
      return table_[i];
    table_[i].key = key;
    used_.push_back (static_cast<std::uint32_t> (i));
    if (2 * used_.size () <= table_.size ())
      return table_[i];
    growTable ();
    return slot (key);
  }

  void
  OctoMapBatchSink::growTable ()
  {
    std::vector<Slot> old (std::max<std::size_t> (1024, table_.size () * 2), Slot ());
    old.swap (table_);
    table_shift_ = 64;
    for (std::size_t n = table_.size (); n > 1; n >>= 1)
      --table_shift_;
    std::vector<std::uint32_t> old_used;
    old_used.swap (used_);
    used_.reserve (table_.size () / 2);
    for (const auto i : old_used)
    {
      Slot &n = slot (old[i].key);  // cannot grow again: the table is at most a quarter full
      n = old[i];
    }
  }

  float
  OctoMapBatchSink::logOdds (std::uint64_t update) const
  {
    return update & 1u ? tree_->getProbMissLog () : tree_->getProbHitLog ();
  }

  bool
  OctoMapBatchSink::saturated (float value, float update) const
  {
    return update >= 0 ? value >= tree_->getClampingThresMaxLog () : value <= tree_->getClampingThresMinLog ();
  }

  // The same result as OcTree::updateNode (key, log_odds, false) called once per update, in any
  // order, for distinct keys: the same leaf values, the same pruning (a node is pruned when its 8
  // children end equal; pruning between updates of one batch would only be undone by the next
  // update below it) and the same inner values (max of the children). But each inner node on the
  // batch's paths is visited, pruned or refreshed once, not once per update below it, and no
  // per-update search from the root is needed for OctoMap's early exit.
  void
  OctoMapBatchSink::applyBelow (octomap::OcTreeNode *node, bool just_created, unsigned depth, const std::uint64_t *b,
                                const std::uint64_t *e)
  {
    const unsigned levels = tree_->getTreeDepth ();
    if (depth == levels)
    {
      if (!saturated (node->getLogOdds (), logOdds (*b)))
        tree_->updateNodeLogOdds (node, logOdds (*b));
      return;
    }
    if (!just_created && !tree_->nodeHasChildren (node))
    {
      // A pruned node: updateNode leaves it alone when every update would stay clamped.
      bool any = false;
      for (auto u = b; u != e && !any; ++u)
        any = !saturated (node->getLogOdds (), logOdds (*u));
      if (!any)
        return;
      tree_->expandNode (node);
    }
    const unsigned shift = 3 * (levels - 1 - depth) + 1;
    for (auto g = b; g != e;)
    {
      const unsigned pos = static_cast<unsigned> (*g >> shift) & 7u;
      auto ge = g + 1;
      while (ge != e && (static_cast<unsigned> (*ge >> shift) & 7u) == pos)
        ++ge;
      bool created = false;
      if (!tree_->nodeChildExists (node, pos))
      {
        tree_->createNodeChild (node, pos);
        created = true;
      }
      applyBelow (tree_->getNodeChild (node, pos), created, depth + 1, g, ge);
      g = ge;
    }
    if (!tree_->pruneNode (node))
      node->updateOccupancyChildren ();
  }

  void
  OctoMapBatchSink::sortUpdates ()
  {
    // LSD radix sort, a byte per pass. A batch's voxels are near each other, so the high bytes of
    // their codes mostly agree and those passes are skipped.
    constexpr int kBytes = 7;  // 48-bit Morton code and the free bit
    std::array<std::array<std::uint32_t, 256>, kBytes> count{};
    for (const auto u : updates_)
      for (int b = 0; b < kBytes; ++b)
        ++count[b][(u >> (8 * b)) & 0xFF];
    sort_scratch_.resize (updates_.size ());
    for (int b = 0; b < kBytes; ++b)
    {
      auto &c = count[b];
      if (c[(updates_.front () >> (8 * b)) & 0xFF] == updates_.size ())
        continue;  // one value in this byte: the pass would not move anything
      std::uint32_t sum = 0;
      for (auto &x : c)
        sum += std::exchange (x, sum);
      for (const auto u : updates_)
        sort_scratch_[c[(u >> (8 * b)) & 0xFF]++] = u;
      updates_.swap (sort_scratch_);
    }
  }

  void
  OctoMapBatchSink::applyUpdates ()
  {
    if (updates_.empty ())
      return;
    sortUpdates ();
    const std::uint64_t *b = updates_.data ();
    const std::uint64_t *e = b + updates_.size ();
    if (tree_->getRoot () == nullptr)
    {
      tree_->updateNode (keyOf (*b), logOdds (*b), false);  // creates the root
      ++b;
    }
    if (b != e)
      applyBelow (tree_->getRoot (), false, 0, b, e);
  }

  bool
  OctoMapBatchSink::addScan (const pcl::PointCloud<PointXYZIL> &cloud, const pcl::Indices &kept,
                             const Eigen::Vector3f &origin)
  {
    const auto scan = static_cast<std::uint32_t> (origins_.size ());
    origins_.push_back (origin);
    const double max_r2 = max_range_ > 0.0 ? max_range_ * max_range_ : -1.0;
    // OctoMap's coordToKeyChecked with the same double product, but an inline floor: without
    // SSE4.1 (no -march here) std::floor is a library call, three per point.
    const double factor = 1.0 / tree_->getResolution ();
    const int centre = 1 << (tree_->getTreeDepth () - 1);  // OctoMap's tree_max_val
    const double lo = -centre, hi = centre;  // floor (v) + centre in [0, 2 centre) iff v in [lo, hi)
    auto toKey = [factor, centre, lo, hi] (float c, octomap::key_type &k) {
      const double v = factor * static_cast<double> (c);
      if (!(v >= lo) | !(v < hi))
        return false;
      int t = static_cast<int> (v);
      t -= v < static_cast<double> (t);
      k = static_cast<octomap::key_type> (t + centre);
      return true;
    };
    octomap::OcTreeKey key;
    for (const auto i : kept)
    {
      const auto &p = cloud[i];
      if (!(std::isfinite (p.x) && std::isfinite (p.y) && std::isfinite (p.z)))
        continue;
      if (max_r2 > 0.0 && (p.getVector3fMap () - origin).squaredNorm () > max_r2)
      {
        // Beyond max range: free space up to max range only (OctoMap's convention).
        if (raycast_)
        {
          const Eigen::Vector3f end = origin + (p.getVector3fMap () - origin).normalized () * static_cast<float> (max_range_);
          ray_ends_.push_back ({scan, end.x (), end.y (), end.z (), true});
        }
        continue;
      }
      if (!toKey (p.x, key[0]) || !toKey (p.y, key[1]) || !toKey (p.z, key[2]))
      {
        ++out_of_range_;
        continue;
      }
      Slot &s = slot (pack (key));
      if (raycast_ && s.last_scan != scan)
      {
        // One ray per voxel and scan, to the voxel's first point of that scan.
        s.last_scan = scan;
        ray_ends_.push_back ({scan, p.x, p.y, p.z, false});
      }
    }
    ++pending_scans_;
    if (pending_scans_ < batch_scans_)
      return false;
    flush ();
    return true;
  }

  void
  OctoMapBatchSink::flush ()
  {
    last_times_ = FlushTimes ();
    if (pending_scans_ == 0)
      return;
    const auto t0 = Clock::now ();
    // One update per voxel at the centroid of the batch's points in it (Eq. 8). The centroid lies
    // in the voxel (its points' convex hull does), so the update addresses the voxel's own key.
    updates_.clear ();
    updates_.reserve (used_.size ());
    for (const auto i : used_)
      updates_.push_back (update (unpack (table_[i].key), false));
    const std::size_t occupied_voxels = updates_.size ();
    last_times_.voxelize_ms = msSince (t0);

    const auto t1 = Clock::now ();
    if (raycast_)
    {
      // Free space along each ray, minus the voxels occupied in this batch (looked up in the table).
      octomap::KeySet free;
      octomap::KeyRay ray;
      auto occupied = [&] (const octomap::OcTreeKey &k) {
        const std::uint64_t pk = pack (k);
        return table_[find (pk)].key == pk;
      };
      for (const auto &e : ray_ends_)
      {
        const auto &o = origins_[e.scan];
        const octomap::point3d end (e.x, e.y, e.z);
        if (tree_->computeRayKeys (octomap::point3d (o.x (), o.y (), o.z ()), end, ray))
          for (const auto &k : ray)
            if (!occupied (k))
              free.insert (k);
        octomap::OcTreeKey ek;
        if (e.cut && tree_->coordToKeyChecked (end, ek) && !occupied (ek))
          free.insert (ek);  // the cut end of a too-long ray is free too
      }
      for (const auto &k : free)
        updates_.push_back (update (k, true));
    }
    // Not lazy: each touched inner node is refreshed on the way back up. A lazy batch would need
    // updateInnerOccupancy(), which walks the whole tree, so a flush would cost more as the map grows.
    applyUpdates ();
    occupied_updates_ += occupied_voxels;
    last_times_.update_ms = msSince (t1);

    for (const auto i : used_)
      table_[i] = Slot ();
    used_.clear ();
    ray_ends_.clear ();
    origins_.clear ();
    pending_scans_ = 0;
  }

  std::uint64_t
  OctoMapBatchSink::countOccupiedVoxels () const
  {
    std::uint64_t n = 0;
    const unsigned depth = tree_->getTreeDepth ();
    for (auto it = tree_->begin_leafs (), end = tree_->end_leafs (); it != end; ++it)
      if (tree_->isNodeOccupied (*it))
        n += 1ull << (3 * (depth - it.getDepth ()));
    return n;
  }

  void
  OctoMapBatchSink::write (const std::string &path) const
  {
    namespace fs = std::filesystem;
    const fs::path target (path);
    const bool full = detail::lowerExtension (target) == ".ot";
    fs::path dir = target.parent_path ();
    if (dir.empty ())
      dir = ".";
    std::error_code ec;
    if (fs::is_directory (target, ec))
      throw std::runtime_error (path + ": is a directory, not a map file");
    if (!fs::is_directory (dir, ec))
      throw std::runtime_error (path + ": directory " + dir.string () + " does not exist");
    const fs::path tmp = dir / ("." + target.filename ().string () + ".tmp-" + std::to_string (::getpid ()));
    bool ok;
    {
      std::ofstream f (tmp, std::ios::binary | std::ios::trunc);
      if (!f)
        throw std::runtime_error (path + ": cannot create " + tmp.string () + ": " + std::strerror (errno));
      detail::MuteStderr mute;
      ok = full ? tree_->write (f) : tree_->writeBinaryConst (f);
      f.flush ();
      ok = ok && f.good ();
      f.close ();
      ok = ok && !f.fail ();
    }
    if (!ok)
    {
      fs::remove (tmp, ec);
      throw std::runtime_error (path + ": cannot write the map (disk full?)");
    }
    fs::rename (tmp, target, ec);
    if (ec)
    {
      fs::remove (tmp, ec);
      throw std::runtime_error (path + ": cannot move the map into place: " + ec.message ());
    }
  }
}
