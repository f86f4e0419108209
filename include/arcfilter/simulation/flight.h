#pragma once

#include <arcfilter/simulation/pose.h>

#include <Eigen/Core>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace arcfilter
{
  namespace simulation
  {
    /** \brief Mission phases of Sec. III-A. */
    enum class FlightPhase : std::uint8_t
    {
      TakeOff = 0,   ///< vertical climb from home
      Approach,      ///< transit to the target conductor, nose towards it
      Insertion,     ///< alignment with the line (yaw) and descent to just above the conductor
      Descent,       ///< slow descent onto the conductor (contact)
      Inspection,    ///< rolling along the conductor, then dwelling on it
      Return         ///< lift-off, transit home, landing
    };

    /** \brief Name of a phase ("take-off", "approach", ...). */
    const char *phaseName (FlightPhase phase);

    /** \brief A LineDrone-like mission: piecewise-linear path, timing from the configured speed.
      *
      * Cruise legs move at the speed (0.5-1 m/s), vertical climb / landing at twice that (max
      * 2 m/s), the final descent onto the conductor at a quarter of it; the drone hovers 2 s
      * between phases. During the approach the nose points at the conductor, during insertion the
      * drone yaws to align with the line (x), and it stays aligned until it has lifted off. The
      * inspection rolls along the conductor (following its sag) for the planned length and then
      * dwells on it for whatever time the requested duration leaves; a requested duration shorter
      * than the mission simply ends the sequence early.
      *
      * The sensor's mount is Plan::mount; the paper's is "side": the VLP-16's spin axis (sensor z)
      * is the drone's lateral axis, its x axis the drone's nose, so it sweeps the drone's vertical
      * x-z plane. Small
      * seeded roll/pitch/heave oscillations emulate wind. Orientation: world z up.
      */
    class Flight
    {
      public:
        /** \brief Mission geometry. */
        struct Plan
        {
          Eigen::Vector3d home = Eigen::Vector3d::Zero ();      ///< ground point
          Eigen::Vector3d contact = Eigen::Vector3d::Zero ();   ///< touch-down point on the conductor
          double cruise_clearance = 4.0;        ///< cruise height above the contact point
          double hover_clearance = 1.2;         ///< insertion ends this far above the conductor
          double sensor_height = 0.35;          ///< sensor height above the conductor when landed
          double inspection_length = 10.0;      ///< rolling distance along +x
          std::function<double (double)> conductor_height;   ///< target conductor z(x)
          std::string mount = "side";           ///< see mountRotation()
        };

        /** \brief A flight of \a duration seconds at \a speed m/s; \a seed drives the wind. */
        Flight (const Plan &plan, double speed, double duration, std::uint64_t seed);

        /** \brief Sensor pose at time t (s since take-off). */
        Pose poseAt (double t) const;
        /** \brief Phase at time t. */
        FlightPhase phaseAt (double t) const;
        /** \brief Drone (body) position at time t, without wind. */
        Eigen::Vector3d positionAt (double t) const;
        /** \brief Requested duration. */
        inline double getDuration () const { return duration_; }
        /** \brief Duration of the complete mission with the default inspection dwell. */
        inline double getMissionDuration () const { return mission_duration_; }
        /** \brief Cruise speed. */
        inline double getSpeed () const { return speed_; }
        /** \brief Rotation from the sensor frame to the drone body frame of \a mount: side (the
          * paper's VLP-16: spin axis along the drone's lateral axis), upright (spin axis up),
          * inverted (upside down under the drone), down (a forward-looking scanner looking down).
          * \throws std::invalid_argument for another name. */
        static Eigen::Matrix3d mountRotation (const std::string &mount = "side");

      private:
        struct Leg
        {
          FlightPhase phase;
          double t0, t1;
          Eigen::Vector3d p0, p1;
          double yaw0, yaw1;
          bool on_conductor;   // z follows the conductor
        };
        void addLeg (FlightPhase phase, const Eigen::Vector3d &p1, double yaw1, double speed, bool on_conductor = false);
        void addHover (FlightPhase phase, double seconds);
        const Leg &legAt (double t) const;

        Plan plan_;
        Eigen::Matrix3d mount_;
        double speed_, duration_, mission_duration_ = 0.0;
        std::vector<Leg> legs_;
        double wind_phase_[6];
        double wind_amplitude_ = 1.0;
    };
  }
}
