#pragma once

#include <cstddef>
#include <functional>
#include <string>

#include <Eigen/Core>
#include <pcl/point_cloud.h>

#include <arcfilter/point_types.h>
#include <arcfilter/io/pose_file.h>

namespace arcfilter
{
  class SequenceReader;
  struct Scan;

  /** \brief How far the world moves between two scans that their poses put in one frame.
    *
    * The later scan is aligned onto the earlier one by generalized ICP (pcl::GeneralizedIterative
    * ClosestPoint: plane to plane, so that a spinning sensor's returns, which land elsewhere along
    * its rings at every turn, match the surface rather than each other), starting from the poses:
    * the rigid motion left over is what the poses failed to account for. D is what that
    * motion does to a point at the later scan's median range, |t| + 2 rho sin(theta / 2) (the
    * bound KISS-ICP uses for its model error), so a rotation counts at the ranges the scan holds.
    *
    * What a temporal filter's memory sees of that motion is how far it moves the scene off its own
    * surfaces: across_m, each aligned point's move along the normal of the earlier scan's surface
    * where it lands. Along structure that motion leaves looking the same (flat ground, a wall
    * along the path) ICP has nothing to hold it and may slide by a few centimetres on a still
    * sensor; such a slide moves nothing off a surface, and across_m stays near zero.
    */
  struct Misregistration
  {
    bool measured = false;       ///< false: too few points in either scan to tell
    double displacement_m = 0.0; ///< D = |t| + 2 rho_med sin(theta / 2)
    /// The motion across the scene: the RMS, over the sampled points that overlap (below), of
    /// each one's move along the normal of the earlier scan's surface where it lands. A slide
    /// along a surface (a flat pad, a wall along the path) moves nothing off it. D when under a
    /// quarter of those points lie on a surface (poles, wires).
    double across_m = 0.0;
    double translation_m = 0.0;  ///< |t| of the residual motion
    double rotation_deg = 0.0;   ///< theta of the residual motion
    double median_range_m = 0.0; ///< rho_med: the later scan's median range from its sensor
    /// Share of the later scan's sampled points with a point of the earlier scan within 0.5 m
    /// once aligned: low when the scans do not see the same things at all.
    double overlap = 0.0;
    std::size_t samples = 0;     ///< points of the later scan used
  };

  /** \brief The residual motion between \a earlier and \a later, both in one (local world) frame,
    * \a later's sensor at its sensor_origin_. Deterministic. */
  Misregistration measureMisregistration (const pcl::PointCloud<PointXYZIL> &earlier,
                                          const pcl::PointCloud<PointXYZIL> &later);

  /** \brief Whether a sequence's poses register its scans, as judged from its first scans. */
  struct RegistrationCheck
  {
    enum class Verdict
    {
      NotChecked,    ///< the poses move (they are trusted), or fewer than two scans
      Registered,    ///< constant poses and scans that stay in place: a still sensor
      Unregistered,  ///< constant poses and scans that move: nobody gave the sensor's motion
      Indeterminate  ///< constant poses, but too little structure to tell
    };
    Verdict verdict = Verdict::NotChecked;
    std::size_t first = 0, last = 0;   ///< the pair of scans (sequence positions) that decided
    Misregistration motion;            ///< measured between them
    double tolerance_m = 0.0;          ///< the motion the filter's memory tolerates at motion.median_range_m
    std::size_t memory_off_from = 0;   ///< Unregistered: the first scan judged on its own
    std::size_t checks = 0;            ///< pairs measured (at the start, then while the poses stay the same)

    /** \brief "registered", "unregistered", "indeterminate", "not checked". */
    static const char *name (Verdict v);
  };

  /** \brief Whether two poses are the same to 1e-9 (m, rad). */
  bool samePose (const Pose &a, const Pose &b);

  /** \brief Unregistered when \a motion's across_m exceeds \a tolerance_m or the scans barely overlap,
    * Indeterminate when it could not be measured, else Registered. */
  RegistrationCheck::Verdict judgeMotion (const Misregistration &motion, double tolerance_m);

  /** \brief Judge the scans from \a first, the first of the reader's scans that reads: when the
    * poses of it and the next \a span scans are all the same (identity, or one constant
    * VIEWPOINT), measure the motion between it and the next scan, then between it and the last of
    * them. The sequence is Unregistered when either moves the scene across its surfaces by more than
    * \a tolerance at the scan's median range
    * (the misplacement the filter's memory absorbs there, such as ratf's support radius R(rho)) or
    * the scans barely overlap, Registered otherwise. Bad files are passed over. Points are taken as
    * the pipeline takes them (\a points_in_world, local frame at \a origin).
    */
  RegistrationCheck checkRegistration (const SequenceReader &reader, const Scan &first, bool points_in_world,
                                       const Eigen::Vector3d &origin, std::size_t span,
                                       const std::function<double (double rho)> &tolerance);
}
