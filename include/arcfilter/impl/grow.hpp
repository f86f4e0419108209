#pragma once

#include <cstddef>

namespace arcfilter
{
  namespace detail
  {
    // Room for n elements and a quarter more. A per-scan buffer that is cleared and refilled
    // (clear () then resize (), or assign ()) gets an exact fit, so it grew again at every scan a
    // little larger than any before, and each growth page-faults the whole buffer anew: with the
    // buffers of two threads' scans in flight, that went on for the first hundred KITTI frames.
    template <typename Vector> void
    reserveWithRoom (Vector &v, std::size_t n)
    {
      if (n > v.capacity ())
        v.reserve (n + n / 4);
    }

    // resize (n) with that room.
    template <typename Vector> void
    resizeWithRoom (Vector &v, std::size_t n)
    {
      reserveWithRoom (v, n);
      v.resize (n);
    }
  }
}
