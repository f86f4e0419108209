#include <arcfilter/filters/ratf/track_store.h>

namespace arcfilter
{
  namespace ratf
  {
    bool
    TrackStore::onTrack (const Eigen::Vector3f &q, double tol, std::uint32_t window, std::uint32_t scan, double reach)
    {
      const float L = static_cast<float> (reach);
      const double L2 = reach * reach, tol2 = tol * tol;
      auto first = track_.from (q.x () - L);
      // Earlier returns within L of q but farther than tol (an arc's own earlier returns lie within
      // tol of it: a particle stays where it was born).
      std::vector<const Point *> &near = near_;
      near.clear ();
      for (auto it = first; it != track_.end () && it->x <= q.x () + L; ++it)
      {
        if (it->scan + window < scan)
          continue;
        const double dx = it->x - q.x (), dy = it->y - q.y (), dz = it->z - q.z ();
        const double d2 = dx * dx + dy * dy + dz * dz;
        if (d2 <= L2 && d2 > tol2)
        {
          // Lone returns this dense (snow, spray, foliage, or R1 switched off) make tracks by chance,
          // and the pairs below would cost their count squared: R10 keeps nothing there.
          if (near.size () == kMaxNear)
            return false;
          near.push_back (&*it);
        }
      }
      // Two of them from scans a < b that q continues at their pace: q = p_b + (p_b - p_a)(s - b)/(b - a).
      for (const Point *a : near)
        for (const Point *b : near)
        {
          if (!(a->scan < b->scan))
            continue;
          // Faster than 2 tol per scan: two returns of one point that stays put (an arc particle)
          // each wander by up to tol, so a slower pair may be one place seen twice.
          const double dx = b->x - a->x, dy = b->y - a->y, dz = b->z - a->z;
          const double gap = static_cast<double> (b->scan - a->scan);
          if (dx * dx + dy * dy + dz * dz <= 4.0 * tol2 * gap * gap)
            continue;
          const double k = static_cast<double> (scan - b->scan) / gap;
          const double ex = b->x + k * dx - q.x (), ey = b->y + k * dy - q.y (), ez = b->z + k * dz - q.z ();
          if (ex * ex + ey * ey + ez * ez <= tol2)
            return true;
        }
      return false;
    }
  }
}
