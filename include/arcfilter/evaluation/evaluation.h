#pragma once

#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>
#include <octomap/OcTree.h>
#include <pcl/point_cloud.h>

#include <arcfilter/point_types.h>

namespace arcfilter
{
  /** \brief A confusion matrix where "positive" means arc noise and the filter's job is to remove it.
    *
    * TP: arc removed; FN: arc kept; FP: real structure removed; TN: real structure kept.
    */
  struct Confusion
  {
    std::uint64_t tp = 0, fn = 0, fp = 0, tn = 0;

    /** \brief (TP + TN) / all, 0 when empty. */
    double accuracy () const;
    /** \brief TP / (TP + FP): the share of removed items that were arcs; 0 when nothing removed. */
    double precision () const;
    /** \brief TP / (TP + FN): the share of arcs removed; 0 when there are no arcs. */
    double recall () const;
    /** \brief 2PR / (P + R), 0 when P + R = 0. */
    double f1 () const;
    /** \brief `{"tp":..,"fn":..,"fp":..,"tn":..,"accuracy":..,"precision":..,"recall":..,"f1":..}`
      * with the four ratios in percent. */
    std::string toJson () const;
  };

  /** \brief Scores a filtered sequence against its labelled raw sequence (Tables V-VI).
    *
    * Feed every scan once with addScan(): the raw labelled points and the kept points, both in
    * the world frame. Definitions, at voxel size `resolution` on the grid floor(p / resolution)
    * (the same grid as an OctoMap of that resolution):
    *  - an arc voxel is a voxel all of whose raw points over the whole sequence are labelled arc;
    *    a real voxel holds at least one raw real point;
    *  - from the kept points (voxelLevel()): a voxel is present when at least one kept point of
    *    any scan falls in it;
    *  - from a map (voxelLevel(map)): a voxel is present when the map's node there is occupied;
    *  - TP = arc voxel absent, FN = arc voxel present, FP = real voxel absent, TN = real voxel present.
    * Point level (pointLevel()): every raw point is one item, kept when it appears in the kept
    * set of its scan (matched on exact coordinates and label).
    */
  class SequenceEvaluator
  {
    public:
      /** \brief Evaluate at voxel size \a resolution metres (> 0). */
      explicit SequenceEvaluator (double resolution = 1.0);

      /** \brief Add one scan: raw labelled points and the kept ones, world frame. */
      void addScan (const pcl::PointCloud<PointXYZIL> &raw, const pcl::PointCloud<PointXYZIL> &kept);

      /** \brief Point-level confusion over all scans added. */
      const Confusion &pointLevel () const { return point_; }
      /** \brief Voxel-level confusion, presence from the kept points. */
      Confusion voxelLevel () const;
      /** \brief Voxel-level confusion, presence from the map's occupied nodes. */
      Confusion voxelLevel (const octomap::OcTree &map) const;

      /** \brief Number of arc voxels and of real voxels seen so far. */
      std::uint64_t arcVoxels () const;
      std::uint64_t realVoxels () const;
      /** \brief One wrongly decided voxel: a real voxel with no kept point (FP) or an arc voxel
        * with a kept point (FN), with what the raw sequence showed of it. */
      struct VoxelError
      {
        bool real;                         ///< true: FP (real structure lost); false: FN (arc kept)
        double x, y, z;                    ///< voxel centre, world frame
        std::uint32_t scans;               ///< scans with raw points of its class in it
        std::uint32_t first_scan, last_scan;
        std::uint32_t points;              ///< raw points of its class
        float min_range, max_range;        ///< distance of those points from their sensor origin
      };
      /** \brief Every FP and FN voxel (presence from the kept points), in no particular order. */
      std::vector<VoxelError> voxelErrors () const;

      /** \brief Kept points that match no raw point of their scan (should be 0). */
      std::uint64_t unmatchedKept () const { return unmatched_; }
      /** \brief Raw points beyond the voxel keys' reach (+-1e6 voxels from the origin): scored at
        * point level only. */
      std::uint64_t outsideVoxelRange () const { return outside_; }

    private:
      struct Cell
      {
        bool real = false;
        bool arc = false;
        bool kept = false;
        // Of the real points (or, while none is real, of the arc points): for voxelErrors().
        std::uint32_t scans = 0, first_scan = 0, last_scan = 0, points = 0;
        float min_range = 0.f, max_range = 0.f;
      };
      std::uint64_t keyOf (float x, float y, float z, bool &ok) const;
      /** Centre of the voxel keyOf() packed into \a key. */
      Eigen::Vector3d centreOf (std::uint64_t key) const;

      double resolution_;
      std::unordered_map<std::uint64_t, Cell> cells_;
      Confusion point_;
      std::uint32_t scan_index_ = 0;
      std::uint64_t unmatched_ = 0;
      std::uint64_t outside_ = 0;
  };
}
