#pragma once

#include <arcfilter/simulation/intensity_model.h>
#include <arcfilter/simulation/pose.h>
#include <arcfilter/simulation/random.h>
#include <arcfilter/simulation/scene.h>

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace arcfilter
{
  namespace simulation
  {
    /** \brief The return (or absence of one) of a single laser firing. */
    struct BeamReturn
    {
      float range = 0.f;          ///< measured range (m); <= 0 means no return
      float intensity = 0.f;      ///< 0-255
      std::uint32_t label = 0u;   ///< LABEL_REAL or LABEL_ARC
    };

    /** \brief What a LiDAR fires in one scan: its pattern and its optics.
      *
      * Spinning: lasers at fixed elevations (a table; lasers may also sit at azimuth offsets from
      * the column, as the VLP-32C's and Ouster's do) fire every azimuth step about the sensor's
      * z axis; the pattern repeats every turn. Rosette: a Risley-prism scanner looking along x
      * (two wedge deflections turning at unrelated rates, a few lasers side by side): a pattern
      * that never repeats. Band: a scanner that turns about z while its beams sweep up and down
      * at a rate unrelated to the turn: a 360 deg band, never the same twice.
      */
    struct LidarModel
    {
      enum class Pattern { Spinning, Rosette, Band };
      std::string name = "vlp16";
      std::string description = "Velodyne VLP-16";
      Pattern pattern = Pattern::Spinning;
      // Spinning
      std::vector<double> elevations_deg;       ///< one per laser, in firing order
      std::vector<double> azimuth_offsets_deg;  ///< one per laser, or empty (none)
      double azimuth_step_deg = 0.2;            ///< between firings of one laser
      /// Set when the table is min + i step, i = 0..lasers-1 (the elevations are then computed so).
      double uniform_min_deg = 0.0, uniform_step_deg = 0.0;
      // Rosette and band
      int points_per_scan = 0;
      int lines = 1;                            ///< lasers side by side
      double field_deg[2] = {0.0, 0.0};         ///< rosette: half-angles of its two wedges; band: lowest, highest elevation
      // Optics and noise
      double max_range = 100.0;
      double min_range = 0.8;
      double range_noise = 0.02;
      double divergence = 3.0e-3;               ///< full angle, rad
      double aperture = 0.005;                  ///< footprint radius at the sensor, m
      double speckle = 0.2;                     ///< log-normal sigma of the per-hit reflectance
      double foliage_depth = 0.35;              ///< m

      /** \brief The model of \a name: vlp16, vlp32, hdl64, os1-64, os1-128, mid360, avia.
        * \throws std::invalid_argument for another name. */
      static LidarModel named (const std::string &name);
      /** \brief The names named() knows. */
      static std::vector<std::string> names ();
      /** \brief Number of lasers (spinning) or of rays per scan. */
      int rays () const;
    };

    /** \brief A LiDAR that ray-casts a Scene with the pattern and optics of a LidarModel.
      *
      * Gaussian range noise, the beam's footprint from its divergence and exit aperture, intensity
      * and detection from an IntensityModel (per-hit reflectance speckle: log-normal), porous
      * foliage (returns from up to foliage_depth inside the crown). Spinning ray index = column *
      * lasers + laser; other patterns in firing order. The sensor frame is the sensor's own (a
      * spinning sensor's z is its spin axis, x its azimuth 0; a rosette looks along x). The pose is
      * held over a scan (a motion-compensated sweep).
      */
    class Lidar
    {
      public:
        using Directions = std::vector<Eigen::Vector3f>;

        /** \brief A Velodyne VLP-16. */
        Lidar () : Lidar (LidarModel::named ("vlp16")) {}
        /** \brief A sensor of \a model. \throws std::invalid_argument for a bad model. */
        explicit Lidar (const LidarModel &model);

        /** \brief The model. */
        inline const LidarModel &getModel () const { return model_; }
        /** \brief Rays per scan. */
        inline int rays () const { return rays_; }
        /** \brief Whether every scan fires the same directions. */
        inline bool repeats () const { return model_.pattern == LidarModel::Pattern::Spinning; }
        /** \brief The unit directions of scan \a index's rays, in the sensor frame. */
        std::shared_ptr<const Directions> directions (int index) const;
        /** \brief The intensity / detection model. */
        inline const IntensityModel &getIntensityModel () const { return intensity_; }
        /** \brief Replace the intensity / detection model. */
        inline void setIntensityModel (const IntensityModel &m) { intensity_ = m; }

        /** \brief Cast the rays \a dirs at \a pose; \a beams gets one entry per ray (label LABEL_REAL). */
        void scan (const Scene &scene, const Pose &pose, const Directions &dirs, Random &rng,
                   std::vector<BeamReturn> &beams) const;

        /** \brief The ray of \a dirs that sees the sensor-frame point \a p: false if none passes
          * within the pattern's spacing of it (outside the field of view, in a gap) or it is out
          * of range. */
        bool nearestRay (const Eigen::Vector3d &p, const Directions &dirs, int &ray, double &range) const;

      private:
        LidarModel model_;
        int rays_ = 0, columns_ = 0;
        std::shared_ptr<const Directions> fixed_;   // a spinning pattern
        std::vector<int> by_elevation_;             // lasers sorted by elevation
        IntensityModel intensity_;
    };
  }
}
