#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <pcl/PCLPointCloud2.h>
#include <pcl/point_cloud.h>

#include <arcfilter/point_types.h>
#include <arcfilter/io/pose_file.h>

namespace arcfilter
{
  /** \brief A bad input file: what() is one line, "FILE: problem". */
  class InputError : public std::runtime_error
  {
    public:
      InputError (const std::filesystem::path &file, const std::string &problem)
        : std::runtime_error (file.string () + ": " + problem), file_ (file) {}
      /** \brief The offending file. */
      const std::filesystem::path &file () const { return file_; }
    private:
      std::filesystem::path file_;
  };

  /** \brief One scan of a sequence, as read from its PCD file. */
  struct Scan
  {
    std::size_t index = 0;                 ///< position in the sequence, from 0
    std::filesystem::path path;            ///< the file it came from
    double stamp = 0.0;                    ///< seconds: index / scan rate, or the pose file's stamp
    Pose pose;                             ///< sensor pose in the world frame
    pcl::PCLPointCloud2::Ptr blob;         ///< the file's points, every field, as stored
    pcl::PointCloud<PointXYZIL>::Ptr points; ///< one entry per blob point, in the file's frame
    Eigen::Vector3d viewpoint_origin = Eigen::Vector3d::Zero ();  ///< the file's VIEWPOINT, as stored (double)
    Eigen::Quaterniond viewpoint_orientation = Eigen::Quaterniond::Identity ();
    bool has_intensity = false;            ///< the file has an 'intensity' field
    bool has_label = false;                ///< the file has a 'label' field
    std::size_t non_finite = 0;            ///< points with a NaN/Inf coordinate (never kept)
  };

  /** \brief The scan's points in the world frame through its pose (as stored when
    * \a points_in_world), with sensor_origin_ / sensor_orientation_ set to the pose. NaN stays NaN.
    * \a world may be *scan.points itself, which is then transformed in place.
    *
    * With an \a origin, the result is in the local frame world - origin: the subtraction is done
    * in double precision (from the file's own values when \a points_in_world), so georeferenced
    * coordinates keep their millimetres in the float cloud. See localOrigin().
    */
  void toWorldFrame (const Scan &scan, bool points_in_world, pcl::PointCloud<PointXYZIL> &world,
                     const Eigen::Vector3d &origin = Eigen::Vector3d::Zero ());

  /** \brief The local origin of a run whose first scan is \a first: where its sensor is (its first
    * finite point when \a points_in_world, as world-frame files often carry no pose), rounded to
    * whole kilometres.
    *
    * Float coordinates are exact to about 6e-5 m within 1 km of the origin and 1e-3 m within 16 km,
    * against a sensor noise of centimetres, so a flight anywhere on Earth is filtered as it would
    * be near (0, 0, 0). Whole kilometres keep voxel grids of any resolution that divides 1000 m
    * aligned with the world's, give (0, 0, 0) for data already near the origin (nothing changes
    * for it), and give the same local coordinates to a flight moved by whole kilometres.
    */
  Eigen::Vector3d localOrigin (const Scan &first, bool points_in_world);

  /** \brief Scans that are not PCD files (the messages of a ROS bag, say), for SequenceReader. */
  class ScanSource
  {
    public:
      virtual ~ScanSource () = default;
      /** \brief Number of scans. */
      virtual std::size_t size () const = 0;
      /** \brief A name for scan \a i: what messages and metrics call it; its filename() is the
        * name of its filtered PCD. */
      virtual std::filesystem::path name (std::size_t i) const = 0;
      /** \brief Scan \a i with its blob, points, pose and stamp (see SequenceReader::fromCloud).
        * May be called from several threads at once for different scans. \throws InputError. */
      virtual void read (std::size_t i, Scan &scan) const = 0;
  };

  /** \brief Streams a PCD sequence in order, one Scan at a time (memory: one scan).
    *
    * Points are taken to be in the sensor frame and the pose is the PCD VIEWPOINT (PCL's
    * sensor_origin_ / sensor_orientation_) unless setPoses() overrides it. Any numeric type of the
    * x, y, z, intensity and label fields is accepted; other fields are carried in Scan::blob.
    */
  class SequenceReader
  {
    public:
      /** \brief Resolve command-line inputs to the ordered list of PCD files.
        *
        * Each input is a directory (its `.pcd` files in natural sort order of their names, so
        * `scan2` comes before `scan10`), a `.pcd` file, or a text list (`@FILE`, or a `.txt` /
        * `.lst` file): one path per line, relative to the list's folder, '#' comments allowed.
        * \throws InputError for a missing or unreadable input or a directory without PCD files.
        */
      static std::vector<std::filesystem::path> listInputs (const std::vector<std::string> &inputs);

      /** \brief The paths named by the text of a list file (one per line, '#' comments, blank
        * lines skipped), relative ones resolved against \a base. Existence is not checked.
        */
      static std::vector<std::filesystem::path> parseList (const std::string &text, const std::filesystem::path &base);

      /** \brief Natural-order comparison of file names ("a2" < "a10"). */
      static bool naturalLess (const std::string &a, const std::string &b);

      /** \brief Read \a files in order; stamps are index / \a scan_rate_hz. */
      explicit SequenceReader (std::vector<std::filesystem::path> files, double scan_rate_hz = 10.0);
      /** \brief Read the scans of \a source in order; files() are their names. */
      explicit SequenceReader (std::shared_ptr<const ScanSource> source, double scan_rate_hz = 10.0);

      /** \brief Override the VIEWPOINT poses, one per file. \throws std::invalid_argument on a count mismatch. */
      void setPoses (std::vector<Pose> poses);

      /** \brief Number of files in the sequence. */
      std::size_t size () const { return files_.size (); }
      /** \brief The files in order. */
      const std::vector<std::filesystem::path> &files () const { return files_; }
      /** \brief Index of the next scan next() will read. */
      std::size_t position () const { return next_; }
      /** \brief Skip the next file without reading it (after a bad file, to go on). */
      void skip () { if (next_ < files_.size ()) ++next_; }

      /** \brief Read the next scan into \a scan; false at the end.
        * \throws InputError for an unreadable, truncated or malformed file; the position then
        * stays on that file (call skip() to go past it).
        */
      bool next (Scan &scan);

      /** \brief Read scan \a i (< size()) as next() would, through \a buffer, without moving the
        * position. Different threads may read different scans at once. \throws InputError.
        */
      void read (std::size_t i, Scan &scan, std::string &buffer) const;

      /** \brief Read one PCD file into \a scan (pose from its VIEWPOINT). \throws InputError. */
      static void readFile (const std::filesystem::path &file, Scan &scan);
      /** \brief readFile() reading through \a buffer, whose memory is kept for the next file. */
      static void readFile (const std::filesystem::path &file, Scan &scan, std::string &buffer);

      /** \brief Parse the bytes of a PCD file as readFile() does; \a file names it in errors. */
      static void parseScan (const std::string &bytes, const std::filesystem::path &file, Scan &scan);

      /** \brief Complete \a scan from its blob (scan.blob, any fields) and the sensor pose
        * \a origin / \a orientation, as a PCD file's are: the fields checked, the points
        * extracted, the pose set. \a file names it in errors. \throws InputError. */
      static void fromCloud (const std::filesystem::path &file, const Eigen::Vector3d &origin,
                             const Eigen::Quaterniond &orientation, Scan &scan);

    private:
      std::vector<std::filesystem::path> files_;
      std::vector<Pose> poses_;
      std::shared_ptr<const ScanSource> source_;
      double scan_rate_hz_;
      std::size_t next_ = 0;
      std::string bytes_;  // a scan file's bytes: one buffer for the sequence, not a fresh one per scan
  };
}
