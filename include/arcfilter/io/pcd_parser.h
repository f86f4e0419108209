#pragma once

#include <string>

#include <Eigen/Geometry>
#include <pcl/PCLPointCloud2.h>

namespace arcfilter
{
  /** \brief Parse the bytes of a PCD file (ascii, binary or binary_compressed) into \a cloud.
    *
    * A strict, bounds-checked reader written for data from many tools: every header value is
    * validated (FIELDS/SIZE/TYPE/COUNT agree, unique field names, POINTS = WIDTH x HEIGHT, sizes
    * that fit in memory), the data must hold exactly what the header promises (a truncated file
    * or a corrupt compressed block is an error, never a partial cloud), and nothing is read out of
    * bounds, whatever the input. \a origin / \a orientation receive the VIEWPOINT in double
    * precision (identity when absent): a georeferenced origin keeps its millimetres.
    * \throws std::runtime_error with a one-line reason (no file name) on any problem.
    */
  void parsePcd (const std::string &bytes, pcl::PCLPointCloud2 &cloud, Eigen::Vector3d &origin,
                 Eigen::Quaterniond &orientation);
}
