#include <arcfilter/filters/ratf/free_space.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace arcfilter
{
  namespace ratf
  {
    int
    FreeSpaceVeto::ringOf (const Eigen::Vector3f &d, const RangeImage &im)
    {
      // ring = lround((el - el_min) / dE), found among the ring boundaries in sin(el) so that no
      // arcsine is needed: el >= B <=> z >= sin(B) |d|. Rings beyond [-1, rings] see no pixel of
      // the image, so they collapse to -2 and rings + 1.
      const double n = std::sqrt (double (d.x ()) * d.x () + double (d.y ()) * d.y () + double (d.z ()) * d.z ());
      const double sz = double (d.z ()) / n;
      return static_cast<int> (std::upper_bound (im.ring_bounds.begin (), im.ring_bounds.end (), sz) -
                               im.ring_bounds.begin ()) - 2;
    }

    int
    FreeSpaceVeto::columnOf (const Geometry &g, const Eigen::Vector3f &d, const RangeImage &im)
    {
      double az = std::atan2 (double (d.y ()), double (d.x ()));
      if (az < 0)
        az += 2 * M_PI;
      return static_cast<int> (std::lround (az / g.azimuth_step)) % im.cols;
    }

    void
    FreeSpaceVeto::build (const Geometry &g, const std::vector<Eigen::Vector3f> &pts, RangeImage &im)
    {
      // pts are in the sensor frame.
      im.cols = std::max (1, static_cast<int> (std::lround (2 * M_PI / g.azimuth_step)));
      double sz_min = 2.0, sz_max = -2.0;  // sin(elevation)
      for (const auto &p : pts)
      {
        const double n = std::sqrt (double (p.x ()) * p.x () + double (p.y ()) * p.y () + double (p.z ()) * p.z ());
        if (!(n > 0.0))
          continue;
        sz_min = std::min (sz_min, double (p.z ()) / n);
        sz_max = std::max (sz_max, double (p.z ()) / n);
      }
      if (!(sz_min <= sz_max))
      {
        im.rings = 0;
        return;
      }
      const double el_min = std::asin (std::max (-1.0, sz_min)), el_max = std::asin (std::min (1.0, sz_max));
      const double de = g.elevation_step;
      im.rings = static_cast<int> (std::lround ((el_max - el_min) / de)) + 1;
      // Boundaries below rings -1 .. rings + 1: B_j = el_min + (j - 0.5) dE, j = -1 .. rings + 1.
      im.ring_bounds.clear ();
      for (int j = -1; j <= im.rings + 1; ++j)
        im.ring_bounds.push_back (std::sin (std::min (M_PI / 2, std::max (-M_PI / 2, el_min + (j - 0.5) * de))));
      // Only rings that hold a return get a row of pixels: a particle far above the scan's rings
      // stretches the elevation span, and a dense image of it was tens of megabytes per scan.
      // The span of the rays' z (sin of elevation) per ring: a laser's rays share one elevation in
      // the sensor frame, so a point whose direction is farther than a footprint from that span
      // cannot be covered by any ray of the ring (an empty ring's span is empty).
      ring_scratch_.resize (pts.size ());
      im.ring_z.assign (2 * static_cast<std::size_t> (im.rings), std::numeric_limits<float>::infinity ());
      for (int ring = 0; ring < im.rings; ++ring)
        im.ring_z[2 * ring + 1] = -std::numeric_limits<float>::infinity ();
      for (std::size_t i = 0; i < pts.size (); ++i)
      {
        const Eigen::Vector3f &p = pts[i];
        const float r = p.norm ();
        int ring = -1;
        if (r > 0.f)
          ring = ringOf (p, im);
        if (ring < 0 || ring >= im.rings)
          ring = -1;
        else
        {
          const float z = p.z () / r;
          im.ring_z[2 * ring] = std::min (im.ring_z[2 * ring], z);
          im.ring_z[2 * ring + 1] = std::max (im.ring_z[2 * ring + 1], z);
        }
        ring_scratch_[i] = ring;
      }
      im.row_start.assign (static_cast<std::size_t> (im.rings), 0);
      std::size_t rows = 0;
      for (int ring = 0; ring < im.rings; ++ring)
        if (im.ring_z[2 * ring] <= im.ring_z[2 * ring + 1])
          im.row_start[ring] = rows++ * static_cast<std::size_t> (im.cols);
      im.pixels.assign (rows * static_cast<std::size_t> (im.cols), Pixel{0.f, 0.f, 0.f, 0.f});
      for (std::size_t i = 0; i < pts.size (); ++i)
      {
        if (ring_scratch_[i] < 0)
          continue;
        const Eigen::Vector3f &p = pts[i];
        const float r = p.norm ();
        Pixel &px = im.pixels[im.row_start[ring_scratch_[i]] + columnOf (g, p, im)];
        if (px.r == 0.f || r < px.r)  // keep the nearest return (conservative for "pass")
        {
          const Eigen::Vector3f d = p / r;
          px = Pixel{d.x (), d.y (), d.z (), r};
        }
      }
    }

    int
    FreeSpaceVeto::vote (const Geometry &g, const RangeImage &im, const Eigen::Vector3f &pw)
    {
      if (im.rings == 0)
        return 0;
      const Eigen::Vector3f q = im.to_sensor * (pw - im.origin);
      const float rho = q.norm ();
      if (!(rho > 0.f))
        return 0;
      const Eigen::Vector3f d = q / rho;
      const double theta = g.divergence / 2 + g.aperture / rho;
      // Compare chords, not cosines: at milliradians a float dot product is 1 to within an ulp or
      // two, so "dot >= cos(theta)" held for every neighbouring beam.
      // 4 sin^2(theta / 2) by its series while theta is small (the next term is below 1e-10 of it).
      const double t2 = theta * theta;
      const double s2 = theta < 0.2 ? t2 * (1.0 - t2 / 12.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0)))
                                    : 4.0 * std::sin (theta / 2) * std::sin (theta / 2);
      const float chord2 = static_cast<float> (s2);
      const double tol = std::max (g.r_min, g.kappa * rho * g.azimuth_step);
      const int ring = ringOf (d, im);
      // Rings whose rays all differ from d by more than the chord in z alone (a lower bound of the
      // chord, with room for float rounding) cannot cover p: skip them, and the azimuth with them.
      const float reach = std::sqrt (chord2) * (1.0f + 1e-4f) + 1e-6f;
      bool rows[3] = {false, false, false}, any = false;
      for (int dr = -1; dr <= 1; ++dr)
      {
        const int rr = ring + dr;
        if (rr < 0 || rr >= im.rings)
          continue;
        rows[dr + 1] = d.z () >= im.ring_z[2 * rr] - reach && d.z () <= im.ring_z[2 * rr + 1] + reach;
        any = any || rows[dr + 1];
      }
      if (!any)
        return 0;
      const int col = columnOf (g, d, im);
      bool pass = false, hit = false;
      for (int dr = -1; dr <= 1; ++dr)
      {
        if (!rows[dr + 1])
          continue;
        const Pixel *row = im.pixels.data () + im.row_start[ring + dr];  // a ring with rays (rows[] said so)
        for (int dc = -1; dc <= 1; ++dc)
        {
          int cc = col + dc;  // col is in [0, cols): wrap without a division
          cc = cc < 0 ? cc + im.cols : (cc >= im.cols ? cc - im.cols : cc);
          const Pixel &px = row[cc];
          if (px.r == 0.f || (Eigen::Vector3f (px.x, px.y, px.z) - d).squaredNorm () > chord2)
            continue;  // no return, or the ray's footprint does not cover p
          if (px.r > rho + tol)
            pass = true;
          else if (px.r >= rho - tol)
            hit = true;
        }
      }
      return hit ? 2 : (pass ? 1 : 0);
    }

    void
    FreeSpaceVeto::votes (const Geometry &g, const Eigen::Vector3f &pw, int &passes, int &hits) const
    {
      passes = hits = 0;
      for (const auto &im : images_)
      {
        const int v = vote (g, im, pw);
        hits += v == 2;
        passes += v == 1;
      }
    }

    bool
    FreeSpaceVeto::says (const Geometry &g, const Eigen::Vector3f &pw, int min_passes, bool any_hit_clears) const
    {
      // The votes of the past scans, newest first, until the outcome is settled: most points of
      // real structure are hit again within a scan or two, and the remaining scans cannot change it.
      int passes = 0, hits = 0;
      std::size_t left = images_.size ();
      for (auto it = images_.rbegin (); it != images_.rend (); ++it)
      {
        const int v = vote (g, *it, pw);
        --left;
        hits += v == 2;
        passes += v == 1;
        const int most = passes + static_cast<int> (left);
        if (most < min_passes || (any_hit_clears ? hits > 0 : most <= hits))
          return false;
        if (!any_hit_clears && passes >= min_passes && passes > hits + static_cast<int> (left))
          return true;
      }
      return passes >= min_passes && (any_hit_clears ? hits == 0 : passes > hits);
    }

    void
    FreeSpaceVeto::trim (std::size_t window)
    {
      while (images_.size () > window)
        images_.pop_front ();
    }

    void
    FreeSpaceVeto::add (const Geometry &g, const std::vector<Eigen::Vector3f> &local, const Eigen::Matrix3f &to_sensor,
                        const Eigen::Vector3f &origin, std::size_t window)
    {
      // The image that leaves the window lends its storage to the new one: a KITTI-size image is
      // megabytes, and a fresh one per scan went to page faults.
      RangeImage im;
      if (images_.size () >= window)
      {
        im = std::move (images_.front ());
        images_.pop_front ();
      }
      im.to_sensor = to_sensor;
      im.origin = origin;
      build (g, local, im);
      images_.push_back (std::move (im));
      trim (window);
    }
  }
}
