#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <octomap/OcTree.h>
#include <pcl/point_cloud.h>
#include <pcl/types.h>

#include <arcfilter/point_types.h>

namespace arcfilter
{
  /** \brief The persistent map of the paper (Sec. IV-B): an OctoMap fed in batches.
    *
    * Kept points accumulate over a batch of scans (the transient buffer window). flush()
    * voxelizes them at the tree resolution r_octree and makes one occupied update per voxel at
    * the batch centroid of its points (Eq. 7-8), instead of one update per point. The updates are
    * applied in one depth-first pass over the tree, which leaves the same tree as calling
    * OcTree::updateNode once per voxel but refreshes each inner node once per batch. With
    * setRaycast(true) the free space between each scan's sensor origin and its voxel centroids is
    * cleared through OctoMap's ray casting; voxels occupied in the batch are never cleared by the
    * same batch.
    *
    * A point outside the octree's addressable range (about +-32768 r_octree) is counted in
    * outOfRange() and dropped, never inserted.
    */
  class OctoMapBatchSink
  {
    public:
      /** \brief Stage times of the last flush(), ms. */
      struct FlushTimes
      {
        double voxelize_ms = 0.0;  ///< one update per occupied voxel
        double update_ms = 0.0;    ///< ray casting, sorting, octree updates (occupied and free), inner-node refresh
      };

      /** \brief A map at \a resolution metres flushed every \a batch_scans scans (>= 1). */
      explicit OctoMapBatchSink (double resolution = 1.0, std::size_t batch_scans = 2);

      /** \brief Hit and miss probabilities of the sensor model (OctoMap defaults 0.7, 0.4). */
      void setProbHitMiss (double hit, double miss);
      /** \brief Clamping thresholds (OctoMap defaults 0.1192, 0.971). */
      void setClampingThresholds (double min, double max);
      /** \brief Clear free space by ray casting from each scan's origin (default off). */
      void setRaycast (bool raycast) { raycast_ = raycast; }
      /** \brief Rays longer than this are cut there and their end not marked occupied; <= 0: no limit. */
      void setMaxRange (double max_range) { max_range_ = max_range; }
      /** \brief Scans per batch. */
      void setBatchScans (std::size_t scans);
      /** \brief Scans per batch. */
      std::size_t getBatchScans () const { return batch_scans_; }

      /** \brief Add the \a kept points (world frame) of one scan seen from \a origin.
        * \return true when this scan completed a batch and the map was updated.
        */
      bool addScan (const pcl::PointCloud<PointXYZIL> &cloud, const pcl::Indices &kept,
                    const Eigen::Vector3f &origin);

      /** \brief Insert what is pending now (end of a sequence); no-op when nothing is. */
      void flush ();

      /** \brief Scans waiting for the next flush. */
      std::size_t pendingScans () const { return pending_scans_; }
      /** \brief Times of the last flush. */
      const FlushTimes &lastFlushTimes () const { return last_times_; }
      /** \brief Points dropped because they were outside the octree's range. */
      std::uint64_t outOfRange () const { return out_of_range_; }
      /** \brief Occupied voxel updates made so far (one per voxel per batch). */
      std::uint64_t occupiedUpdates () const { return occupied_updates_; }
      /** \brief Occupied voxels at full resolution (a pruned node counts for all it covers). */
      std::uint64_t countOccupiedVoxels () const;

      /** \brief The map. */
      const octomap::OcTree &tree () const { return *tree_; }

      /** \brief Write the map atomically (temporary file, then rename): `.ot` writes the full
        * probabilistic tree, anything else (`.bt`) the compact binary tree. The live tree is not
        * pruned or changed. \throws std::runtime_error "FILE: problem" on failure.
        */
      void write (const std::string &path) const;

    private:
      // The occupied voxels of the open batch, in an open-addressing table reused from batch to
      // batch: O(points) with no per-point allocation, and only the V voxels are sorted.
      struct Slot
      {
        std::uint64_t key = kEmpty;
        std::uint32_t last_scan = ~0u;  // raycast: the last scan that cast a ray to this voxel
      };
      struct RayEnd
      {
        std::uint32_t scan;
        float x, y, z;
        bool cut;  // a too-long ray cut at max range: free, not occupied
      };
      static constexpr std::uint64_t kEmpty = ~0ull;
      std::size_t find (std::uint64_t key) const;
      Slot &slot (std::uint64_t key);
      void growTable ();
      float logOdds (std::uint64_t update) const;
      bool saturated (float value, float update) const;
      void sortUpdates ();
      void applyUpdates ();
      void applyBelow (octomap::OcTreeNode *node, bool just_created, unsigned depth, const std::uint64_t *b,
                       const std::uint64_t *e);

      std::unique_ptr<octomap::OcTree> tree_;
      std::size_t batch_scans_;
      bool raycast_ = false;
      double max_range_ = -1.0;
      std::vector<Slot> table_;
      unsigned table_shift_ = 64;           // 64 - log2 (table size)
      std::vector<std::uint32_t> used_;     // indices of the table's filled slots
      std::vector<RayEnd> ray_ends_;
      std::vector<std::uint64_t> updates_;  // a batch's voxel updates, see update() in the source
      std::vector<std::uint64_t> sort_scratch_;
      std::vector<Eigen::Vector3f> origins_;
      std::size_t pending_scans_ = 0;
      std::uint64_t out_of_range_ = 0;
      std::uint64_t occupied_updates_ = 0;
      FlushTimes last_times_;
  };
}
