#pragma once

#include <cstddef>

#include <Eigen/Core>

namespace arcfilter
{
  namespace ratf
  {
    /** \brief ratf's R9 without rings: the plane through a return's supporters in its disc, from
      * their moments, and whether the return floats in front of it.
      */
    class DiscPlane
    {
      public:
        /** \brief Add a supporter at \a d from the return. */
        void add (const Eigen::Vector3d &d)
        {
          ++n_;
          sum_ += d;
          sum2_ += d * d.transpose ();
        }
        /** \brief The supporters span a plane (four or more, spread along its second axis by more
          * than \a sigmas times their spread off it), and the return lies on the side of it where
          * the sensor is, at \a to_sensor from the return, farther from it than \a sigmas times
          * the supporters' spread off it plus \a tol. */
        bool inFront (const Eigen::Vector3d &to_sensor, double sigmas, double tol) const;

      private:
        std::size_t n_ = 0;
        Eigen::Vector3d sum_ = Eigen::Vector3d::Zero ();
        Eigen::Matrix3d sum2_ = Eigen::Matrix3d::Zero ();
    };
  }  // namespace ratf
}  // namespace arcfilter
