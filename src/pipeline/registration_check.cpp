#include <arcfilter/pipeline/registration_check.h>
#include <arcfilter/io/sequence_reader.h>
#include <arcfilter/filters/impl/radius_count.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
#include <vector>

#include <Eigen/Eigenvalues>
#include <pcl/common/centroid.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/registration/gicp.h>

namespace arcfilter
{
  namespace
  {
    // Aligning a few thousand points spread over the scene fixes six degrees of freedom to
    // millimetres; the scan they are aligned to is used whole.
    constexpr std::size_t kSamples = 2000, kMinPoints = 200;
    // Correspondences are sought within a radius that shrinks as the alignment settles: wide
    // enough at first for a vehicle's 1-3 m between scans, tight at the end, where only the
    // structure seen in both scans pulls.
    constexpr double kStages[] = {4.0, 2.0, 1.0, 0.5};
    constexpr double kOverlapRadius = 0.5;
    // Scans of one place from one spot share nearly all their points, whatever the noise (a
    // snowfall is a tenth of a scan); scans that share under half do not see the same scene.
    constexpr double kMinOverlap = 0.5;
    // Earlier points that give the normal of the surface an aligned point lands on.
    constexpr int kNormal[] = {8, 32, 128};
  }

  Misregistration
  measureMisregistration (const pcl::PointCloud<PointXYZIL> &earlier, const pcl::PointCloud<PointXYZIL> &later)
  {
    Misregistration r;
    pcl::PointCloud<pcl::PointXYZ>::Ptr target (new pcl::PointCloud<pcl::PointXYZ>);
    for (const auto &p : earlier)
      if (detail::isFinitePoint (p))
        target->push_back (pcl::PointXYZ (p.x, p.y, p.z));
    std::vector<std::size_t> usable;
    const Eigen::Vector3f sensor = later.sensor_origin_.head<3> ();
    for (std::size_t i = 0; i < later.size (); ++i)
      if (detail::isFinitePoint (later[i]) && (later[i].getVector3fMap () - sensor).norm () > 0.5f)  // the drone's own frame
        usable.push_back (i);
    if (target->size () < kMinPoints || usable.size () < kMinPoints)
      return r;

    // An even stride through the stored order spreads the samples over the whole sweep.
    pcl::PointCloud<pcl::PointXYZ>::Ptr source (new pcl::PointCloud<pcl::PointXYZ>);
    const std::size_t n = std::min (kSamples, usable.size ());
    std::vector<double> ranges;
    for (std::size_t s = 0; s < n; ++s)
    {
      const auto &p = later[usable[s * usable.size () / n]];
      source->push_back (pcl::PointXYZ (p.x, p.y, p.z));
      ranges.push_back ((p.getVector3fMap () - sensor).norm ());
    }
    std::nth_element (ranges.begin (), ranges.begin () + ranges.size () / 2, ranges.end ());
    r.median_range_m = ranges[ranges.size () / 2];
    r.samples = n;

    pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
    icp.setInputSource (source);
    icp.setInputTarget (target);
    icp.setMaximumIterations (30);
    icp.setTransformationEpsilon (1e-10);
    icp.setEuclideanFitnessEpsilon (1e-10);
    Eigen::Matrix4f motion = Eigen::Matrix4f::Identity ();
    pcl::PointCloud<pcl::PointXYZ> aligned;
    for (const double d : kStages)
    {
      icp.setMaxCorrespondenceDistance (d);
      icp.align (aligned, motion);
      motion = icp.getFinalTransformation ();
    }
    const Eigen::Matrix3d rotation = motion.topLeftCorner<3, 3> ().cast<double> ();
    r.translation_m = motion.topRightCorner<3, 1> ().cast<double> ().norm ();
    const double theta = Eigen::AngleAxisd (rotation).angle ();
    r.rotation_deg = theta * 180.0 / M_PI;
    r.displacement_m = r.translation_m + 2.0 * r.median_range_m * std::sin (theta / 2.0);

    // Overlap, and the motion across the earlier scan's surfaces: each aligned point's move along
    // the normal of the surface it lands on. A spinning sensor's nearest returns lie along one
    // ring, which gives no normal: the neighbourhood grows until it spans a surface (its second
    // axis at least a quarter of its first), and a point on a wire or pole that never does counts
    // in the overlap only.
    pcl::KdTreeFLANN<pcl::PointXYZ> tree;
    tree.setInputCloud (target);
    pcl::Indices index;
    std::vector<float> sq;
    std::size_t near = 0, normals = 0;
    double across2 = 0.0;
    for (std::size_t i = 0; i < aligned.size (); ++i)
    {
      if (tree.nearestKSearch (aligned[i], 1, index, sq) < 1 || sq[0] > kOverlapRadius * kOverlapRadius)
        continue;
      ++near;
      for (const int k : kNormal)
      {
        const int found = tree.nearestKSearch (aligned[i], k, index, sq);
        if (found < 3)
          break;
        Eigen::Vector4d centroid;
        Eigen::Matrix3d cov;
        pcl::compute3DCentroid (*target, index, centroid);
        pcl::computeCovarianceMatrix (*target, index, centroid, cov);
        const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig (cov);
        if (!(eig.eigenvalues () (1) * 16.0 >= eig.eigenvalues () (2)))
          continue;
        const Eigen::Vector3d normal = eig.eigenvectors ().col (0);
        const Eigen::Vector3d move = (aligned[i].getVector3fMap () - (*source)[i].getVector3fMap ()).cast<double> ();
        across2 += normal.dot (move) * normal.dot (move);
        ++normals;
        break;
      }
    }
    r.overlap = static_cast<double> (near) / static_cast<double> (aligned.size ());
    // A scene of poles and wires has no surface to slide along: the motion counts whole there.
    r.across_m = 4 * normals >= near && normals > 0 ? std::sqrt (across2 / static_cast<double> (normals)) : r.displacement_m;
    r.measured = true;
    return r;
  }

  RegistrationCheck::Verdict
  judgeMotion (const Misregistration &motion, double tolerance_m)
  {
    if (!motion.measured)
      return RegistrationCheck::Verdict::Indeterminate;
    if (motion.across_m > tolerance_m || motion.overlap < kMinOverlap)
      return RegistrationCheck::Verdict::Unregistered;
    return RegistrationCheck::Verdict::Registered;
  }

  const char *
  RegistrationCheck::name (Verdict v)
  {
    switch (v)
    {
      case Verdict::Registered: return "registered";
      case Verdict::Unregistered: return "unregistered";
      case Verdict::Indeterminate: return "indeterminate";
      default: return "not checked";
    }
  }

  bool
  samePose (const Pose &a, const Pose &b)
  {
    return (a.t - b.t).norm () <= 1e-9 && a.q.angularDistance (b.q) <= 1e-9;
  }

  RegistrationCheck
  checkRegistration (const SequenceReader &reader, const Scan &first, bool points_in_world, const Eigen::Vector3d &origin,
                     std::size_t span, const std::function<double (double)> &tolerance)
  {
    RegistrationCheck c;
    // \a first and the next span scans that read; the check never fails a run, a bad file is
    // reported when the run reaches it.
    std::vector<Scan> scans = {first};
    std::string buffer;
    for (std::size_t i = first.index + 1; i < reader.size () && scans.size () < span + 1; ++i)
      try
      {
        Scan s;
        reader.read (i, s, buffer);
        if (!samePose (first.pose, s.pose))
          return c;  // poses that move are taken as given
        scans.push_back (std::move (s));
      }
      catch (const InputError &)
      {
      }
    if (scans.size () < 2)
      return c;
    auto local = [&] (const Scan &s) {
      pcl::PointCloud<PointXYZIL> cloud;
      toWorldFrame (s, points_in_world, cloud, origin);
      return cloud;
    };
    const auto earliest = local (first);
    // The next scan first (a vehicle's motion shows at once), then the far end of the span (a slow
    // drift adds up over the scans the filter remembers).
    std::vector<std::size_t> later = {1};
    if (scans.size () > 2)
      later.push_back (scans.size () - 1);
    for (const std::size_t j : later)
    {
      c.first = first.index;
      c.last = scans[j].index;
      c.motion = measureMisregistration (earliest, local (scans[j]));
      c.tolerance_m = tolerance (c.motion.median_range_m);
      ++c.checks;
      c.verdict = judgeMotion (c.motion, c.tolerance_m);
      if (c.verdict != RegistrationCheck::Verdict::Registered)
        return c;
    }
    return c;
  }
}
