#pragma once

#include <filesystem>

#include <string>
#include <vector>

#include <pcl/conversions.h>
#include <pcl/types.h>

#include <arcfilter/io/sequence_reader.h>

namespace arcfilter
{
  /** \brief Write \a cloud as a binary PCD, fields packed in their order, VIEWPOINT in full float
    * precision (PCL's own writer keeps 6 significant digits: ~1e-4 m off at 100 m).
    * Not atomic by itself. \throws std::runtime_error "PATH: problem" when the write fails.
    * \a buffer, if given, holds the packed points and keeps its memory for the next call.
    * \a points, if given, are the points written, in their order (indices into \a cloud).
    */
  void writePcdBinary (const std::string &path, const pcl::PCLPointCloud2 &cloud,
                       const Eigen::Vector4f &origin, const Eigen::Quaternionf &orientation,
                       std::vector<char> *buffer = nullptr, const pcl::Indices *points = nullptr);
  /** \brief writePcdBinary with a double-precision VIEWPOINT, written in the fewest digits that
    * read back as the same doubles: a georeferenced VIEWPOINT read by SequenceReader is written
    * back as it was. */
  void writePcdBinary (const std::string &path, const pcl::PCLPointCloud2 &cloud,
                       const Eigen::Vector3d &origin, const Eigen::Quaterniond &orientation,
                       std::vector<char> *buffer = nullptr, const pcl::Indices *points = nullptr);

  /** \brief writePcdBinary for a typed cloud, with its sensor_origin_ / sensor_orientation_. */
  template <typename PointT> void
  writePcdBinary (const std::string &path, const pcl::PointCloud<PointT> &cloud)
  {
    pcl::PCLPointCloud2 blob;
    pcl::toPCLPointCloud2 (cloud, blob);
    writePcdBinary (path, blob, cloud.sensor_origin_, cloud.sensor_orientation_);
  }

  /** \brief Writes filtered scans as binary PCDs under their input file names.
    *
    * The kept points are copied byte for byte from the scan as read, so every field (x y z,
    * intensity, label and any other) and the VIEWPOINT come out unchanged. Each file is written
    * to a temporary name and renamed into place, so a file in the output directory is always
    * complete.
    */
  class PcdSequenceWriter
  {
    public:
      /** \brief Create (if needed) and check \a output_dir. \throws InputError when not writable. */
      explicit PcdSequenceWriter (const std::filesystem::path &output_dir);

      /** \brief Write the \a kept points of \a scan; returns the file written. \throws InputError.
        * One call at a time: the writer keeps its buffers from scan to scan.
        */
      std::filesystem::path write (const Scan &scan, const pcl::Indices &kept);

      /** \brief The output directory. */
      const std::filesystem::path &directory () const { return dir_; }

    private:
      std::filesystem::path dir_;
      std::vector<char> packed_;  // the kept points, packed for the file
  };
}
