#pragma once

#include <arcfilter/point_types.h>
#include <arcfilter/simulation/arc_model.h>
#include <arcfilter/simulation/environment.h>
#include <arcfilter/simulation/flight.h>
#include <arcfilter/simulation/lidar.h>

#include <nlohmann/json.hpp>
#include <pcl/point_cloud.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace arcfilter
{
  namespace simulation
  {
    /** \brief Options of a simulated flight (the pcd_simulate options). */
    struct SimulationConfig
    {
      int environment = 1;          ///< 1, 2 or 3 (Table III)
      std::uint64_t seed = 1;
      int scans = 0;                ///< number of scans; <= 0: the environment's Table III count
      double speed = 0.75;          ///< cruise speed, m/s (0.5-1 in the paper)
      double arc_rate = -1.0;       ///< arc particles per second while arcing; < 0: the model default
      bool arcs = true;             ///< false: the noise-free twin flight (same real returns)
      double arc_distance = 6.0;    ///< arcing is possible within this distance of an energized conductor (m)
      /** Generative per-axis spread of the particles (m). Only visible particles are kept (the
        * vertical VLP-16 sees a +-15 deg slab around the drone's x-z plane), which narrows the
        * lateral spread and widens the along-line one; these values were calibrated so that the
        * observed arc points reproduce Table I's standard deviations (13.77, 12.29, 8.81). */
      Eigen::Vector3d arc_stddev = Eigen::Vector3d (12.0, 20.0, 8.5);
      int threads = 1;              ///< worker threads for multi-scan calls (results do not depend on it)
      std::string sensor = "vlp16"; ///< LidarModel::named()
      /// Flight::mountRotation(); empty: the sensor's usual one (vlp16: side, the paper's; other
      /// spinning sensors: upright; mid360: inverted; avia: down)
      std::string mount;
    };

    /** \brief One simulated scan. */
    struct SimulatedScan
    {
      int index = 0;
      double stamp = 0.0;                      ///< s since take-off
      FlightPhase phase = FlightPhase::TakeOff;
      bool arcing = false;                     ///< arcing possible in this slot
      Pose pose;                               ///< sensor pose, as written to VIEWPOINT
      pcl::PointCloud<PointXYZIL> cloud;       ///< sensor frame, sensor_origin_/orientation_ set
      int arc_points = 0;
      int occluded_real = 0;                   ///< real returns replaced by a nearer arc return
      std::vector<std::uint64_t> arc_ids;      ///< particle id of each arc point, in cloud order
    };

    /** \brief Per-scan counts recorded in the manifest. */
    struct ScanSummary
    {
      int index = 0;
      double stamp = 0.0;
      FlightPhase phase = FlightPhase::TakeOff;
      bool arcing = false;
      int points = 0;
      int arc_points = 0;
      int voxels = 0;        ///< occupied 1 m world voxels
      int arc_voxels = 0;    ///< of which contain an arc point
    };

    /** \brief A power-line LiDAR flight with ground-truth arc labels.
      *
      * Wires an Environment (scene), a Flight (poses), a Lidar (ray casting) and an ArcModel.
      * Each scan is a pure function of (config, index): scans can be made in any order and in
      * parallel with identical results.
      *
      * Arc returns: every particle alive in a scan is transformed to the sensor frame and
      * assigned to the ray whose direction is nearest (nearest laser within +-1 deg, nearest
      * 0.2 deg column); its point lies on that ray at the particle's range (+ range noise). If the
      * ray's real return is nearer, the particle is occluded and not seen; otherwise it replaces
      * the real return (or fills a ray that saw nothing). Real returns are computed first from a
      * stream that arcs never touch, so the noise-free twin (arcs = false) is the same scan with
      * arc points removed and the occluded real returns back. Particles are only born where the
      * sensor can see them at birth (in range, in the field of view, above the ground, and with
      * nothing real in front of them along their ray), as the paper's statistics are of observed
      * points; with the vertical mount this narrows the lateral spread, which
      * SimulationConfig::arc_stddev compensates.
      *
      * Points are ordered by column then laser, like a Velodyne driver's output.
      */
    class Simulator
    {
      public:
        /** \brief Set up a flight; throws std::invalid_argument on bad options. */
        explicit Simulator (const SimulationConfig &config);

        /** \brief Number of scans of the flight. */
        inline int scanCount () const { return scans_; }
        /** \brief Simulate scan \a index (0 <= index < scanCount()). Thread-safe. */
        SimulatedScan simulateScan (int index) const;
        /** \brief Simulate scans [begin, end) with config.threads workers, in order. */
        std::vector<SimulatedScan> simulateRange (int begin, int end) const;
        /** \brief Arc emission state of slot \a slot. */
        ArcEmission emissionAt (int slot) const;
        /** \brief Counts of a simulated scan (voxels in the world frame, 1 m). */
        static ScanSummary summarize (const SimulatedScan &scan);

        /** \brief Manifest JSON: parameters, seed, environment, per-scan counts and totals. */
        nlohmann::json manifest (const std::vector<ScanSummary> &summaries) const;

        /** \brief Write NNNNNN.pcd (binary) per scan and manifest.json into \a directory (created).
          * \param[in] progress called after each written scan with (done, total), may be empty
          * \param[out] error the reason on failure
          * \return true on success
          */
        bool writeSequence (const std::string &directory,
                            const std::function<void (int, int)> &progress, std::string &error) const;

        /** \brief The configuration (with defaults resolved). */
        inline const SimulationConfig &getConfig () const { return config_; }
        /** \brief The environment. */
        inline const Environment &getEnvironment () const { return *environment_; }
        /** \brief The flight. */
        inline const Flight &getFlight () const { return *flight_; }
        /** \brief The sensor. */
        inline const Lidar &getSensor () const { return sensor_; }
        /** \brief The arc model. */
        inline const ArcModel &getArcModel () const { return *arc_model_; }
        /** \brief Scan period (0.1 s). */
        static constexpr double kScanPeriod = 0.1;

      private:
        Pose quantizedPose (int index) const;

        SimulationConfig config_;
        int scans_ = 0;
        std::shared_ptr<Environment> environment_;
        std::shared_ptr<Flight> flight_;
        std::shared_ptr<ArcModel> arc_model_;
        Lidar sensor_;
    };
  }
}
