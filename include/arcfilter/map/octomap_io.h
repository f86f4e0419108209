#pragma once

#include <memory>
#include <string>

#include <octomap/OcTree.h>

namespace arcfilter
{
  /** \brief Load an OcTree from a `.bt` (compact binary) or `.ot` (full) file.
    * \throws std::runtime_error "FILE: problem" when it is missing or not an OcTree map.
    */
  std::unique_ptr<octomap::OcTree> readOctoMap (const std::string &path);
}
