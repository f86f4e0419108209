#include <arcfilter/filters/ratf/mount_store.h>

namespace arcfilter
{
  namespace ratf
  {
    bool
    MountStore::mounted (const Eigen::Vector3f &qs, const Eigen::Vector3f &qw, double tol, std::uint32_t P,
                         std::uint32_t window, std::uint32_t scan) const
    {
      const float T = static_cast<float> (tol);
      const double tol2 = tol * tol;
      auto it = store_.from (qs.x () - T);
      for (; it != store_.end () && it->x <= qs.x () + T; ++it)
      {
        if (it->scan + P > scan || it->scan + window < scan)
          continue;
        const double dx = it->x - qs.x (), dy = it->y - qs.y (), dz = it->z - qs.z ();
        if (dx * dx + dy * dy + dz * dz > tol2)
          continue;
        const double ex = it->wx - qw.x (), ey = it->wy - qw.y (), ez = it->wz - qw.z ();
        if (ex * ex + ey * ey + ez * ez > 4.0 * tol2)
          return true;
      }
      return false;
    }
  }
}
