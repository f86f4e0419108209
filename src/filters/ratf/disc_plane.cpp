#include <arcfilter/filters/ratf/disc_plane.h>

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

namespace arcfilter
{
  namespace ratf
  {
    bool
    DiscPlane::inFront (const Eigen::Vector3d &to_sensor, double sigmas, double tol) const
    {
      // Fewer than four returns always lie on a plane, as R6's shape test has it.
      if (n_ < 4)
        return false;
      const double inv = 1.0 / static_cast<double> (n_);
      const Eigen::Vector3d m = sum_ * inv;
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es (sum2_ * inv - m * m.transpose ());
      if (es.info () != Eigen::Success)
        return false;
      // The return sits at the origin: its offset from the plane is -n.m, the sensor's n.(s - m).
      const Eigen::Vector3d normal = es.eigenvectors ().col (0);
      const double off = -normal.dot (m), sensor = normal.dot (to_sensor - m);
      const double sigma = std::sqrt (std::max (0.0, es.eigenvalues () (0)));
      // Returns on a line (a wire, an edge) span no plane; R9's wire test judges them.
      const double across = std::sqrt (std::max (0.0, es.eigenvalues () (1)));
      return across > sigmas * sigma && off * sensor > 0.0 && std::fabs (off) > sigmas * sigma + tol;
    }
  }  // namespace ratf
}  // namespace arcfilter
