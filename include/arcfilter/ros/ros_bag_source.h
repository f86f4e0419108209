#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <arcfilter/impl/file_name.hpp>
#include <arcfilter/io/sequence_reader.h>

namespace arcfilter
{
  /** \brief The sensor_msgs/PointCloud2 messages of one topic of a ROS 1 bag, as scans.
    *
    * Each cloud's pose is the transform from its header.frame_id to the world frame at its
    * header.stamp, from the bag's /tf and /tf_static (interpolated as tf2 does); with
    * points_in_world the clouds are already in the world frame and no transform is needed.
    * Every field of the cloud is kept in Scan::blob as the message holds it (organized clouds and
    * point_step padding included), so the filtered scans carry them through. Scan i is named
    * BAG/NNNNNN.pcd (its position on the topic), the name its filtered PCD gets.
    *
    * Needs arcfilter built with ROS 1 (the arcfilter::ros target). Every error is an InputError
    * of one line: a bag that is truncated or not indexed says that `rosbag reindex` may help.
    */
  class RosBagSource : public ScanSource
  {
    public:
      struct Options
      {
        std::string topic;             ///< the cloud topic; empty: the bag's only PointCloud2 topic
        std::string world_frame;       ///< empty: the root of the tf tree above the clouds' frame
        bool points_in_world = false;  ///< the clouds are in the world frame: no tf needed
        /// nav_msgs/Odometry topic giving the poses instead of /tf: each message is the transform
        /// header.frame_id -> child_frame_id, joined to the clouds' frame by /tf_static if needed.
        std::string odom_topic;
      };

      RosBagSource (const std::filesystem::path &bag, const Options &options);
      ~RosBagSource () override;

      std::size_t size () const override;
      std::filesystem::path name (std::size_t i) const override;
      void read (std::size_t i, Scan &scan) const override;

      /** \brief The cloud topic read. */
      const std::string &topic () const;
      /** \brief The world frame poses are looked up in (empty with points_in_world). */
      const std::string &worldFrame () const;

      /** \brief Whether \a path names a bag (ends in .bag, in any case). Needs no ROS. */
      static bool isBag (const std::filesystem::path &path) { return detail::lowerExtension (path) == ".bag"; }

    private:
      struct Impl;
      std::unique_ptr<Impl> impl_;
  };
}
