#include <arcfilter/filters/ratf/shadow_index.h>

#include <algorithm>
#include <cmath>

namespace arcfilter
{
  namespace ratf
  {
    void
    ShadowIndex::begin (double azimuth_step)
    {
      // At least 3 buckets (the search looks at one on each side) and at most 2^20, whatever the
      // step (a NaN one included).
      const double step = azimuth_step > 1e-6 ? azimuth_step : 1e-6;
      const double n = std::clamp (std::floor (4.0 / step), 3.0, 1048576.0);
      per_unit_ = static_cast<float> (n / 4.0);
      start_.assign (static_cast<std::size_t> (n) + 1, 0);
      wanted_.assign (static_cast<std::size_t> (n), 0);
      pending_.clear ();
      of_.clear ();
      sorted_.clear ();
    }

    void
    ShadowIndex::want (const Eigen::Vector3f &u)
    {
      const std::size_t n = wanted_.size (), b = bucket (u.x (), u.y ());
      wanted_[(b + n - 1) % n] = wanted_[b] = wanted_[(b + 1) % n] = 1;
    }

    void
    ShadowIndex::commit ()
    {
      // A counting sort by bucket.
      const std::size_t n = wanted_.size ();
      std::fill (start_.begin (), start_.end (), 0u);
      for (std::size_t i = 0; i < pending_.size (); ++i)
        ++start_[of_[i] + 1];
      for (std::size_t b = 0; b < n; ++b)
        start_[b + 1] += start_[b];
      sorted_.resize (pending_.size ());
      fill_.assign (start_.begin (), start_.end () - 1);
      for (std::size_t i = 0; i < pending_.size (); ++i)
        sorted_[fill_[of_[i]]++] = pending_[i];
      pending_.clear ();
      of_.clear ();
    }
  }
}
