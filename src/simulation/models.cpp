// Flight and arc particles (no PCL here: these compile fast).
#include <arcfilter/point_types.h>
#include <arcfilter/simulation/arc_model.h>
#include <arcfilter/simulation/flight.h>
#include <arcfilter/simulation/random.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace arcfilter
{
namespace simulation
{
namespace
{
  constexpr double kPi = 3.14159265358979323846;
  constexpr double kDeg = kPi / 180.0;
  constexpr std::uint64_t kStreamWind = 6ull << 56;
  constexpr std::uint64_t kStreamArcSlot = 2ull << 56;
  constexpr std::uint64_t kStreamBurst = 3ull << 56;
  constexpr std::uint64_t kStreamJitter = 4ull << 56;

  inline double wrapAngle (double a)
  {
    while (a > kPi) a -= 2 * kPi;
    while (a < -kPi) a += 2 * kPi;
    return a;
  }
}

// ---------------------------------------------------------------- Flight
const char *
phaseName (FlightPhase phase)
{
  switch (phase)
  {
    case FlightPhase::TakeOff: return "take-off";
    case FlightPhase::Approach: return "approach";
    case FlightPhase::Insertion: return "insertion";
    case FlightPhase::Descent: return "descent";
    case FlightPhase::Inspection: return "inspection";
    case FlightPhase::Return: return "return";
  }
  return "unknown";
}

Eigen::Matrix3d
Flight::mountRotation (const std::string &mount)
{
  Eigen::Matrix3d m;
  if (mount == "side")  // sensor x -> body x (nose), sensor y -> body -z, sensor z (spin axis) -> body y (left)
    m << 1, 0, 0,
         0, 0, 1,
         0, -1, 0;
  else if (mount == "upright")  // the sensor's frame is the body's
    m.setIdentity ();
  else if (mount == "inverted")  // upside down under the drone: sensor z -> body -z, y -> -y
    m << 1, 0, 0,
         0, -1, 0,
         0, 0, -1;
  else if (mount == "down")  // looking down: sensor x (a forward-looking scanner's axis) -> body -z, z -> body x
    m << 0, 0, 1,
         0, 1, 0,
         -1, 0, 0;
  else
    throw std::invalid_argument ("unknown mount '" + mount + "' (expected side, upright, inverted or down)");
  return m;
}

void
Flight::addLeg (FlightPhase phase, const Eigen::Vector3d &p1, double yaw1, double speed, bool on_conductor)
{
  Leg leg;
  leg.phase = phase;
  leg.t0 = legs_.empty () ? 0.0 : legs_.back ().t1;
  leg.p0 = legs_.empty () ? plan_.home : legs_.back ().p1;
  leg.yaw0 = legs_.empty () ? 0.0 : legs_.back ().yaw1;
  leg.p1 = p1;
  leg.yaw1 = yaw1;
  const double dist = (p1 - leg.p0).norm ();
  const double turn = std::fabs (wrapAngle (yaw1 - leg.yaw0)) / (20.0 * kDeg);   // 20 deg/s
  leg.t1 = leg.t0 + std::max (dist / speed, turn);
  leg.on_conductor = on_conductor;
  legs_.push_back (leg);
}

void
Flight::addHover (FlightPhase phase, double seconds)
{
  Leg leg;
  leg.phase = phase;
  leg.t0 = legs_.empty () ? 0.0 : legs_.back ().t1;
  leg.p0 = leg.p1 = legs_.empty () ? plan_.home : legs_.back ().p1;
  leg.yaw0 = leg.yaw1 = legs_.empty () ? 0.0 : legs_.back ().yaw1;
  leg.t1 = leg.t0 + seconds;
  leg.on_conductor = !legs_.empty () && legs_.back ().on_conductor;
  legs_.push_back (leg);
}

Flight::Flight (const Plan &plan, double speed, double duration, std::uint64_t seed)
  : plan_ (plan), mount_ (mountRotation (plan.mount)), speed_ (speed), duration_ (duration)
{
  if (!(speed > 0.0))
    throw std::invalid_argument ("flight speed must be > 0");
  if (!plan_.conductor_height)
    plan_.conductor_height = [c = plan.contact] (double) { return c.z (); };
  plan_.home.z () += 0.3;   // sensor height on the landing gear
  const double climb = std::min (2.0 * speed, 2.0);
  const Eigen::Vector3d home = plan_.home, contact = plan_.contact;
  const double cruise = contact.z () + plan_.cruise_clearance;
  const double heading = std::atan2 (contact.y () - home.y (), contact.x () - home.x ());
  const double sensor_h = plan_.sensor_height;

  addHover (FlightPhase::TakeOff, 1.0);
  addLeg (FlightPhase::TakeOff, Eigen::Vector3d (home.x (), home.y (), cruise), 0.0, climb);
  addHover (FlightPhase::Approach, 2.0);
  addLeg (FlightPhase::Approach, legs_.back ().p1, heading, speed);   // turn the nose to the line
  addLeg (FlightPhase::Approach, Eigen::Vector3d (contact.x (), contact.y (), cruise), heading, speed);
  addHover (FlightPhase::Insertion, 2.0);
  addLeg (FlightPhase::Insertion, legs_.back ().p1, 0.0, speed);      // align with the line
  addLeg (FlightPhase::Insertion, Eigen::Vector3d (contact.x (), contact.y (), contact.z () + plan_.hover_clearance), 0.0,
          0.5 * speed);
  addHover (FlightPhase::Descent, 2.0);
  addLeg (FlightPhase::Descent, Eigen::Vector3d (contact.x (), contact.y (), contact.z () + sensor_h), 0.0, 0.25 * speed, true);
  const double x_end = contact.x () + plan_.inspection_length;
  addLeg (FlightPhase::Inspection, Eigen::Vector3d (x_end, contact.y (), plan_.conductor_height (x_end) + sensor_h), 0.0, speed,
          true);
  // the rest of the mission, to know how long a dwell on the line fits in the requested duration
  std::vector<Leg> before = legs_;
  const double t_insp_end = legs_.back ().t1;
  auto add_return = [&] {
    const Eigen::Vector3d p = legs_.back ().p1;
    addLeg (FlightPhase::Return, Eigen::Vector3d (p.x (), p.y (), cruise), 0.0, speed);
    addHover (FlightPhase::Return, 2.0);
    addLeg (FlightPhase::Return, Eigen::Vector3d (home.x (), home.y (), cruise), 0.0, climb);   // transit home
    addLeg (FlightPhase::Return, home, 0.0, climb);
    addHover (FlightPhase::Return, 1.0);
  };
  addHover (FlightPhase::Inspection, 2.0);
  add_return ();
  mission_duration_ = legs_.back ().t1;
  const double dwell = 2.0 + std::max (0.0, duration - mission_duration_);
  legs_ = before;
  (void) t_insp_end;
  addHover (FlightPhase::Inspection, dwell);
  add_return ();
  if (legs_.back ().t1 < duration)
    addHover (FlightPhase::Return, duration - legs_.back ().t1 + 1.0);
  mission_duration_ = std::max (mission_duration_, legs_.back ().t1);

  Random rng (seed, kStreamWind);
  for (double &p : wind_phase_)
    p = rng.uniform (0.0, 2 * kPi);
  wind_amplitude_ = 1.0;
}

const Flight::Leg &
Flight::legAt (double t) const
{
  for (const Leg &leg : legs_)
    if (t < leg.t1)
      return leg;
  return legs_.back ();
}

FlightPhase
Flight::phaseAt (double t) const
{
  return legAt (t).phase;
}

Eigen::Vector3d
Flight::positionAt (double t) const
{
  const Leg &leg = legAt (t);
  const double f = leg.t1 > leg.t0 ? std::clamp ((t - leg.t0) / (leg.t1 - leg.t0), 0.0, 1.0) : 1.0;
  Eigen::Vector3d p = leg.p0 + f * (leg.p1 - leg.p0);
  if (leg.on_conductor && leg.phase == FlightPhase::Inspection && leg.p0.x () != leg.p1.x ())
    p.z () = plan_.conductor_height (p.x ()) + plan_.sensor_height;
  return p;
}

Pose
Flight::poseAt (double t) const
{
  const Leg &leg = legAt (t);
  const double f = leg.t1 > leg.t0 ? std::clamp ((t - leg.t0) / (leg.t1 - leg.t0), 0.0, 1.0) : 1.0;
  const double yaw = leg.yaw0 + f * wrapAngle (leg.yaw1 - leg.yaw0);
  // wind: small roll / pitch / yaw / position oscillations, damped when sitting on the conductor
  const double a = leg.on_conductor ? 0.25 : 1.0;
  const bool grounded = legs_.size () > 1 && (t < legs_[0].t1 || t >= legs_.back ().t0 - 1e-9) &&
                        (positionAt (t) - plan_.home).norm () < 1e-6;
  const double w = grounded ? 0.0 : a * wind_amplitude_;
  const double roll = w * 0.8 * kDeg * std::sin (2 * kPi * 0.37 * t + wind_phase_[0]);
  const double pitch = w * 0.8 * kDeg * std::sin (2 * kPi * 0.29 * t + wind_phase_[1]);
  const double dyaw = w * 0.5 * kDeg * std::sin (2 * kPi * 0.11 * t + wind_phase_[2]);
  Eigen::Vector3d p = positionAt (t);
  p.x () += w * 0.04 * std::sin (2 * kPi * 0.23 * t + wind_phase_[3]);
  p.y () += w * 0.04 * std::sin (2 * kPi * 0.19 * t + wind_phase_[4]);
  p.z () += w * 0.03 * std::sin (2 * kPi * 0.31 * t + wind_phase_[5]);
  const Eigen::Matrix3d body = (Eigen::AngleAxisd (yaw + dyaw, Eigen::Vector3d::UnitZ ()) *
                                Eigen::AngleAxisd (pitch, Eigen::Vector3d::UnitY ()) *
                                Eigen::AngleAxisd (roll, Eigen::Vector3d::UnitX ())).toRotationMatrix ();
  Pose pose;
  pose.translation = p;
  pose.rotation = Eigen::Quaterniond (body * mount_).normalized ();
  return pose;
}

// ---------------------------------------------------------------- ArcModel
ArcModel::ArcModel (const Parameters &params, std::uint64_t seed) : params_ (params), seed_ (seed)
{
  if (params_.rate < 0.0)
    throw std::invalid_argument ("arc rate must be >= 0");
  if (!(params_.burst_probability > 0.0 && params_.burst_probability <= 1.0))
    throw std::invalid_argument ("burst probability must be in (0, 1]");
}

bool
ArcModel::burstActive (int slot) const
{
  if (slot < 0)
    return false;
  const int per_window = std::max (1, static_cast<int> (std::lround (params_.burst_window / params_.scan_period)));
  Random rng (seed_, kStreamBurst | static_cast<std::uint64_t> (slot / per_window));
  return rng.uniform () < params_.burst_probability;
}

std::vector<ArcParticle>
ArcModel::bornAt (int slot, const ArcEmission &emission, const AcceptFunction &accept) const
{
  std::vector<ArcParticle> out;
  if (slot < 0 || !emission.active || params_.rate <= 0.0 || !burstActive (slot))
    return out;
  Random rng (seed_, kStreamArcSlot | static_cast<std::uint64_t> (slot));
  const int n = rng.poisson (params_.rate * params_.scan_period / params_.burst_probability);
  for (int i = 0; i < n; ++i)
  {
    bool ok = false;
    Eigen::Vector3d p = emission.point;
    for (int tries = 0; tries < params_.max_tries && !ok; ++tries)
    {
      const Eigen::Vector3d off (params_.mean_offset.x () + params_.stddev.x () * rng.normal (),
                                 params_.mean_offset.y () + params_.stddev.y () * rng.normal (),
                                 params_.mean_offset.z () + params_.stddev.z () * rng.normal ());
      if (off.norm () > params_.max_distance)
        continue;
      p = emission.point + off;
      ok = !accept || accept (slot, p);
    }
    ArcParticle a;
    a.id = (static_cast<std::uint64_t> (slot) << 12) | static_cast<std::uint64_t> (i);
    a.birth_scan = slot;
    const double u = rng.uniform ();
    double acc = 0.0;
    a.lifetime = kMaxLifetime;
    for (int k = 0; k < kMaxLifetime; ++k)
    {
      acc += params_.lifetime_pmf[k];
      if (u < acc)
      {
        a.lifetime = k + 1;
        break;
      }
    }
    a.reflectance = static_cast<float> (params_.reflectance_min *
                                        std::pow (params_.reflectance_max / params_.reflectance_min, rng.uniform ()));
    a.cos_incidence = static_cast<float> (rng.uniform (0.3, 1.0));
    a.position = p;
    if (ok)
      out.push_back (a);
  }
  return out;
}

std::vector<ArcParticle>
ArcModel::aliveAt (int scan, const EmissionFunction &emission, const AcceptFunction &accept) const
{
  std::vector<ArcParticle> out;
  for (int s = std::max (0, scan - kMaxLifetime + 1); s <= scan; ++s)
  {
    const ArcEmission e = emission ? emission (s) : ArcEmission ();
    if (!e.active || !burstActive (s))
      continue;
    for (const ArcParticle &a : bornAt (s, e, accept))
      if (a.birth_scan + a.lifetime > scan)
        out.push_back (a);
  }
  return out;
}

Eigen::Vector3d
ArcModel::positionAt (const ArcParticle &particle, int scan) const
{
  if (scan <= particle.birth_scan || params_.jitter <= 0.0)
    return particle.position;
  Random rng (seed_, kStreamJitter ^ (particle.id << 4) ^ static_cast<std::uint64_t> (scan - particle.birth_scan));
  return particle.position +
         params_.jitter * Eigen::Vector3d (rng.normal (), rng.normal (), rng.normal ());
}

double
ArcModel::meanLifetimeScans () const
{
  double m = 0.0, s = 0.0;
  for (int k = 0; k < kMaxLifetime; ++k)
  {
    m += (k + 1) * params_.lifetime_pmf[k];
    s += params_.lifetime_pmf[k];
  }
  return s > 0.0 ? m / s : 0.0;
}

}
}
