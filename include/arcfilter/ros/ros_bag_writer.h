#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include <pcl/types.h>

namespace arcfilter
{
  /** \brief A copy of a ROS 1 bag in which each cloud of one topic is replaced by its kept points.
    *
    * Every message of the input bag is copied in time order with its connection header. Each
    * message of the cloud topic becomes its filtered cloud: the same header, fields and point
    * layout, only the kept points (an organized cloud becomes one row). With a removed topic the
    * removed points are also written, on that topic, with the same header. The output is written
    * to a temporary name and renamed into place by finish(), so a reader never sees half a bag.
    * Every error is a std::runtime_error of one line.
    */
  class RosBagWriter
  {
    public:
      /** \brief Open \a input (read) and a temporary beside \a output (write). */
      RosBagWriter (const std::filesystem::path &input, const std::string &topic, const std::filesystem::path &output,
                    const std::string &removed_topic = "");
      ~RosBagWriter ();

      /** \brief Cloud \a i of the topic (in increasing order) keeps \a kept: copies the messages
        * before it, then its filtered cloud. Clouds passed over (skipped as bad) are left out. */
      void write (std::size_t i, const pcl::Indices &kept);

      /** \brief Copies the rest of the bag (with \a complete; else it ends at the last cloud
        * written, as an interrupted run does) and moves it into place. */
      void finish (bool complete = true);

    private:
      struct Impl;
      std::unique_ptr<Impl> impl_;
  };
}
