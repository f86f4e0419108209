#pragma once

#include <memory>
#include <string>

#include <Eigen/Core>
#include <octomap/OcTree.h>

namespace arcfilter
{
  /** \brief Load an OcTree from a `.bt` (compact binary) or `.ot` (full) file.
    * \throws std::runtime_error "FILE: problem" when it is missing or not an OcTree map.
    */
  std::unique_ptr<octomap::OcTree> readOctoMap (const std::string &path);

  /** \brief The sidecar that says where a map's frame is: \a map_path + ".origin". */
  std::string mapOriginPath (const std::string &map_path);

  /** \brief Write \a origin beside the map at \a map_path (atomically): the map's coordinates are
    * world - origin. \throws std::runtime_error "FILE: problem". */
  void writeMapOrigin (const std::string &map_path, const Eigen::Vector3d &origin);

  /** \brief The origin written beside the map at \a map_path; (0, 0, 0) when there is no sidecar
    * (a map in the world frame). \throws std::runtime_error "FILE: problem" when it is malformed. */
  Eigen::Vector3d readMapOrigin (const std::string &map_path);
}
