#pragma once

// A ROS bag as the tools' input: the one place that knows whether this build can read one.
#include <memory>
#include <string>

#include <arcfilter/ros/ros_bag_source.h>

namespace arcfilter_apps
{
  /** The clouds of \a bag; a build without ROS refuses it in one line. */
  inline std::shared_ptr<arcfilter::RosBagSource>
  openBag (const std::string &bag, const arcfilter::RosBagSource::Options &options)
  {
#ifdef ARCFILTER_HAS_ROS
    return std::make_shared<arcfilter::RosBagSource> (bag, options);
#else
    (void) options;
    throw arcfilter::InputError (bag, "reading a ROS bag needs arcfilter built with ROS 1 "
                                      "(scripts/install_deps.sh installs it; then rebuild)");
#endif
  }
}
