#include <arcfilter/filters/sensor_geometry.h>
#include <arcfilter/filters/impl/radius_count.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <pcl/kdtree/kdtree_flann.h>

namespace arcfilter
{
  namespace
  {
    constexpr std::size_t kMinReturns = 1000, kSamples = 2000;
    // Enough neighbours in direction to reach the next ring of a sensor whose rings are up to
    // about 40 azimuth steps apart (VLP-16: 10, HDL-64E: 2-3).
    constexpr int kNeighbours = 128;
    constexpr double kDeg = M_PI / 180.0;
    // The ring gap by elevation: bins of half a degree, each from 8 samples or more.
    constexpr double kBin = 0.5;
    constexpr std::size_t kMinPerBin = 8;

    double
    quantile (std::vector<double> v, double q)
    {
      if (v.empty ())
        return 0.0;
      const auto k = static_cast<std::size_t> (q * static_cast<double> (v.size () - 1) + 0.5);
      std::nth_element (v.begin (), v.begin () + k, v.end ());
      return v[k];
    }

    double
    wrapPi (double a)
    {
      while (a > M_PI)
        a -= 2 * M_PI;
      while (a < -M_PI)
        a += 2 * M_PI;
      return a;
    }
  }

  SensorGeometry
  measureSensorGeometry (const pcl::PointCloud<PointXYZIL> &scan, bool quick)
  {
    SensorGeometry g;
    pcl::PointCloud<pcl::PointXYZ>::Ptr dirs (new pcl::PointCloud<pcl::PointXYZ>);
    dirs->reserve (scan.size ());
    std::vector<double> ranges;  // per direction
    Eigen::Matrix3d moment = Eigen::Matrix3d::Zero ();
    for (const auto &p : scan)
    {
      if (!detail::isFinitePoint (p))
        continue;
      const Eigen::Vector3d v (p.x, p.y, p.z);
      const double r = v.norm ();
      if (r < 0.5)  // the airframe, and the sensor's own housing
        continue;
      const Eigen::Vector3d u = v / r;
      moment += u * u.transpose ();
      dirs->push_back (pcl::PointXYZ (static_cast<float> (u.x ()), static_cast<float> (u.y ()), static_cast<float> (u.z ())));
      ranges.push_back (r);
    }
    g.returns = dirs->size ();
    g.range_p99_m = quantile (ranges, 0.99);
    if (g.returns < kMinReturns)
    {
      g.why = "too few returns (" + std::to_string (g.returns) + ") to measure";
      return g;
    }
    pcl::KdTreeFLANN<pcl::PointXYZ> tree;
    tree.setInputCloud (dirs);
    const std::size_t n = std::min (quick ? kSamples / 4 : kSamples, g.returns);
    std::vector<std::size_t> sample_ids;
    for (std::size_t s = 0; s < n; ++s)
      sample_ids.push_back (s * g.returns / n);
    pcl::Indices nn;
    std::vector<float> sq;
    auto chord = [&] (std::size_t i, pcl::index_t j) {
      return (Eigen::Vector3d ((*dirs)[j].x, (*dirs)[j].y, (*dirs)[j].z) - Eigen::Vector3d ((*dirs)[i].x, (*dirs)[i].y, (*dirs)[i].z))
        .normalized ();
    };
    // The spacing between neighbouring returns, whatever the pattern: the angle to each sample's
    // nearest distinct direction (chord = angle at these sizes). The chords to them seed the spin
    // axis when the band's axis does not (below).
    Eigen::Matrix3d nearest_chords = Eigen::Matrix3d::Zero ();
    {
      std::vector<double> nearest;
      for (const std::size_t i : sample_ids)
        if (tree.nearestKSearch ((*dirs)[i], 4, nn, sq) > 1)
          for (std::size_t k = 0; k < nn.size (); ++k)
            if (static_cast<std::size_t> (nn[k]) != i && sq[k] >= 1e-12f)
            {
              nearest.push_back (std::sqrt (static_cast<double> (sq[k])));
              const Eigen::Vector3d d = chord (i, nn[k]);
              nearest_chords += d * d.transpose ();
              break;
            }
      g.spacing_deg = quantile (nearest, 0.5) / kDeg;
    }
    g.measured = g.spacing_deg > 0.0;
    g.pattern = "no rings";
    moment /= static_cast<double> (g.returns);
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es (moment);
    // A sweep's directions: thin along the axis, spread in the plane across it. A full turn of rings
    // spread evenly over +-E deg gives m = 1/2 - sin(2E) / 4E along the axis and (1 - m) / 2 each way
    // across: 0.62 of it for the widest spinning sensors (+-52.6 deg), 0.8 at +-59 deg. A dome of
    // rings (0-90 deg above the plane across its axis) is spread most along its axis and alike
    // across it, each way half of it (0.39 from 10 deg up): that axis seeds the search instead. A
    // rosette looking forward is a narrower cap (0.1 for an even 35 deg cone) and is not searched.
    Eigen::Vector3d a;
    const auto &m = es.eigenvalues ();
    if (m[0] < 0.8 * m[1])
      a = es.eigenvectors ().col (0).normalized ();
    else if (m[1] < 0.8 * m[2] && m[1] >= 0.4 * m[2])
      a = es.eigenvectors ().col (2).normalized ();
    else
    {
      g.why = "the returns do not sweep a band about an axis";
      return g;
    }
    Eigen::Vector3d e1, e2;
    auto setFrame = [&] () {
      if (a.z () < 0.0)
        a = -a;
      e1 = (std::abs (a.x ()) < 0.9 ? Eigen::Vector3d::UnitX () : Eigen::Vector3d::UnitY ()).cross (a).normalized ();
      e2 = a.cross (e1);
    };
    setFrame ();
    auto azEl = [&] (const pcl::PointXYZ &q, double &az, double &el) {
      const Eigen::Vector3d u (q.x, q.y, q.z);
      az = std::atan2 (u.dot (e2), u.dot (e1));
      el = std::asin (std::clamp (u.dot (a), -1.0, 1.0));
    };

    // Pass 1: each sample's nearest neighbour along its ring, the one of its nearest that differs
    // from it in azimuth alone. Chords along rings are perpendicular to the spin axis whatever the
    // ring's elevation, so the axis is the direction least spread among them: the band's axis
    // seeds it, and a sweep that sees only part of its turn (a side-mounted sensor on the ground,
    // half of it sky) is set right by the chords in two or three rounds.
    std::vector<double> along_steps;
    std::size_t along = 0;
    double flatness = 1.0;
    // Rounds with a loose test of "along" (elevation change below 0.3 of the azimuth change) set
    // the axis; the last, strict one (0.1) counts the returns that have such a neighbour: on a
    // pattern without rings a neighbour passes it by chance, at 1 - (1 - 2 atan(0.1) / pi)^6 =
    // 0.32 for six neighbours in random directions.
    auto search = [&] {
      bool strict = false;
      for (int round = 0; round < 6; ++round)
      {
        along_steps.clear ();
        along = 0;
        const double slope = strict ? 0.1 : 0.3;
        Eigen::Matrix3d chords = Eigen::Matrix3d::Zero ();
        for (const std::size_t i : sample_ids)
        {
          if (tree.nearestKSearch ((*dirs)[i], 7, nn, sq) < 2)
            continue;
          double az0, el0;
          azEl ((*dirs)[i], az0, el0);
          for (std::size_t k = 0; k < nn.size (); ++k)
          {
            if (static_cast<std::size_t> (nn[k]) == i || sq[k] < 1e-12f)  // itself, or a second return
              continue;
            double az, el;
            azEl ((*dirs)[nn[k]], az, el);
            const double daz = std::abs (wrapPi (az - az0)), del = std::abs (el - el0);
            if (del < slope * daz * std::cos (el0))
            {
              ++along;
              along_steps.push_back (daz);
              const Eigen::Vector3d d = chord (i, nn[k]);
              chords += d * d.transpose ();
              break;
            }
          }
        }
        if (along < n / 4 || strict)
          break;
        const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> cs (chords);
        flatness = cs.eigenvalues ()[0] / std::max (1e-12, cs.eigenvalues ()[1]);
        const Eigen::Vector3d next = cs.eigenvectors ().col (0).normalized ();
        strict = std::abs (next.dot (a)) > std::cos (0.01 * kDeg) || round == 4;
        a = next;
        setFrame ();
      }
    };
    search ();
    // A sweep that returns from part of its turn only (an upright sensor flown high, whose lower
    // rings alone reach the ground, on one side) can seed the axis far enough off that few of the
    // loose rounds' neighbours pass as "along". The chords to the nearest returns seed it again:
    // where a step along the rings is shorter than the spacing across them, the nearest return is
    // mostly the next one along the ring, and the chords lie across the axis. With a fraction f of
    // them across the rings of a full turn, their least moment is 2f / (1 - f) of the next; a pattern
    // without rings has its nearest returns every way (near 1), and is not searched again when
    // that exceeds 0.5 (f = 1/5).
    if (along < n / 4)
    {
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> cs (nearest_chords);
      if (cs.eigenvalues ()[0] < 0.5 * cs.eigenvalues ()[1])
      {
        a = cs.eigenvectors ().col (0).normalized ();
        setFrame ();
        flatness = 1.0;
        search ();
      }
    }
    g.spin_axis = a;
    g.tilt_deg = std::acos (std::clamp (a.z (), -1.0, 1.0)) / kDeg;
    g.along_ring_share = static_cast<double> (along) / static_cast<double> (n);
    const double da = quantile (along_steps, 0.5);
    if (along < n / 4 || !(da > 0.0))
    {
      g.why = "few returns have a neighbour along a ring";
      return g;
    }
    // Rings: nearly every return has a neighbour along its ring, and the chords to them lie in one
    // plane (on a pattern without rings, such as a rosette, they point every way).
    auto decide = [&] {
      g.azimuth_step_deg = da / kDeg;
      g.chord_flatness = flatness;
      if (g.along_ring_share >= 0.8 && flatness < 0.05)
        g.pattern = "rings";
      else
        g.why = g.along_ring_share < 0.8 ? "few returns have a neighbour along a ring" : "the chords along rings do not lie across one axis";
    };
    if (quick)
    {
      decide ();
      return g;
    }
    // Pass 2: from each sample, the nearest return across the rings.
    std::vector<double> across;
    std::vector<std::pair<double, double> > by_elevation;
    for (const std::size_t i : sample_ids)
    {
      const int found = tree.nearestKSearch ((*dirs)[i], kNeighbours, nn, sq);
      double az0, el0;
      azEl ((*dirs)[i], az0, el0);
      double best = -1.0;
      for (int k = 0; k < found; ++k)
      {
        double az, el;
        azEl ((*dirs)[nn[k]], az, el);
        const double daz = std::abs (wrapPi (az - az0)) * std::cos (el0), del = std::abs (el - el0);
        // Beyond the ring's own jitter (a fraction of a step), and more across than along.
        if (del > 0.5 * da && del >= daz && (best < 0.0 || del < best))
          best = del;
      }
      if (best > 0.0)
      {
        across.push_back (best);
        by_elevation.emplace_back (el0, best);
      }
    }
    if (across.size () < n / 4)
    {
      g.why = "few returns have a neighbour across the rings";
      return g;
    }
    g.samples = across.size ();
    g.ring_spacing_deg = quantile (across, 0.5) / kDeg;
    g.ring_spacing_p10_deg = quantile (across, 0.1) / kDeg;
    g.ring_spacing_p90_deg = quantile (across, 0.9) / kDeg;
    // The same, by elevation: a table whose rings crowd at the horizon and thin out towards its
    // ends (a VLP-32C, an HDL-64E's two blocks) has a gap of its own at each elevation.
    std::sort (by_elevation.begin (), by_elevation.end ());
    for (std::size_t b = 0; b < by_elevation.size ();)
    {
      const double bin = std::floor (by_elevation[b].first / (kBin * kDeg));
      std::vector<double> gaps;
      std::size_t e = b;
      for (; e < by_elevation.size () && std::floor (by_elevation[e].first / (kBin * kDeg)) == bin; ++e)
        gaps.push_back (by_elevation[e].second);
      if (gaps.size () >= kMinPerBin)
        g.ring_gaps_deg.emplace_back ((bin + 0.5) * kBin, quantile (gaps, 0.5) / kDeg);
      b = e;
    }
    decide ();
    return g;
  }
}
