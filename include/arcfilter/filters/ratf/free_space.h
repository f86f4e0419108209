#pragma once

#include <cmath>
#include <cstddef>
#include <deque>
#include <vector>

#include <Eigen/Core>

namespace arcfilter
{
  namespace ratf
  {
    /** \brief ratf's R4, the free-space veto: the last W scans kept as range images in their
      * sensor's (ring, azimuth) grid. A past ray that passed through a point's place and went on
      * says the place was empty then; a return there that persists is real, one that does not
      * is not. Opt-in: on the measured data it cost accuracy and three times the time.
      */
    class FreeSpaceVeto
    {
      public:
        /** \brief The beam model the votes need. */
        struct Geometry
        {
          double azimuth_step = 0.2 * M_PI / 180.0;    ///< dA, rad
          double elevation_step = 2.0 * M_PI / 180.0;  ///< dE, rad
          double divergence = 3.0e-3;                  ///< full beam divergence, rad
          double aperture = 0.005;                     ///< footprint radius at the sensor, m
          double kappa = 3.0, r_min = 0.1;             ///< range tolerance max(r_min, kappa rho dA)
        };
        /** \brief Keep at most \a window scans (the oldest go first). */
        void trim (std::size_t window);
        void clear () { images_.clear (); }
        std::size_t scans () const { return images_.size (); }

        /** \brief Add a scan: \a local are its finite returns in the sensor frame, \a to_sensor
          * and \a origin the world-to-sensor rotation and the sensor's world position. At most
          * \a window scans are kept; the one that leaves lends its storage to the new one. */
        void add (const Geometry &g, const std::vector<Eigen::Vector3f> &local, const Eigen::Matrix3f &to_sensor,
                  const Eigen::Vector3f &origin, std::size_t window);

        /** \brief The stored scans' counts for world point \a pw: rays that passed it, returns at it. */
        void votes (const Geometry &g, const Eigen::Vector3f &pw, int &passes, int &hits) const;
        /** \brief passes >= \a min_passes and (no hit, with \a any_hit_clears; else passes > hits),
          * newest scan first, stopping once the outcome is settled. */
        bool says (const Geometry &g, const Eigen::Vector3f &pw, int min_passes, bool any_hit_clears) const;

      private:
        struct Pixel
        {
          float x, y, z;  // the return's direction (unit)
          float r;        // its range; 0: no return
        };
        struct RangeImage
        {
          Eigen::Matrix3f to_sensor;   // world -> sensor rotation
          Eigen::Vector3f origin;
          int rings = 0, cols = 0;
          std::vector<double> ring_bounds;     // sin of the elevations between rings -2 .. rings + 1
          std::vector<Pixel> pixels;           // the rows of the rings that hold a return
          std::vector<std::size_t> row_start;  // per ring: its row in pixels (rings with a return)
          std::vector<float> ring_z;           // per ring: lowest and highest z of its rays' directions
        };
        static int ringOf (const Eigen::Vector3f &d, const RangeImage &im);
        static int columnOf (const Geometry &g, const Eigen::Vector3f &d, const RangeImage &im);
        void build (const Geometry &g, const std::vector<Eigen::Vector3f> &pts, RangeImage &im);
        /** One past scan's vote on world point pw: 0 none, 1 pass, 2 hit. */
        static int vote (const Geometry &g, const RangeImage &im, const Eigen::Vector3f &pw);

        std::deque<RangeImage> images_;
        std::vector<int> ring_scratch_;
    };
  }
}
