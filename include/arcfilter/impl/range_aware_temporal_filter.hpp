#pragma once

#include <arcfilter/impl/grow.hpp>
#include <arcfilter/range_aware_temporal_filter.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>

#include <Eigen/Eigenvalues>

#include <pcl/type_traits.h>

namespace arcfilter
{
  namespace detail
  {
    inline std::uint64_t
    ratfPack (std::int64_t x, std::int64_t y, std::int64_t z)
    {
      const std::int64_t o = 1 << 20;
      return (std::uint64_t ((x + o) & 0x1FFFFF) << 42) | (std::uint64_t ((y + o) & 0x1FFFFF) << 21) |
             std::uint64_t ((z + o) & 0x1FFFFF);
    }

    // murmur3's 64-bit finaliser: ratfPack puts z in the low bits, and a table indexed by low
    // bits needs x and y mixed into them.
    inline std::size_t
    ratfHash (std::uint64_t k)
    {
      k ^= k >> 33;
      k *= 0xff51afd7ed558ccdull;
      k ^= k >> 33;
      k *= 0xc4ceb9fe1a85ec53ull;
      k ^= k >> 33;
      return static_cast<std::size_t> (k);
    }

    // R7 reads the intensity only of point types that have one.
    template <typename PointT> inline float
    ratfIntensity (const PointT &p)
    {
      if constexpr (pcl::traits::has_intensity_v<PointT>)
        return p.intensity;
      else
        return std::numeric_limits<float>::infinity ();
    }
  }
}

template <typename PointT> std::uint32_t
arcfilter::RangeAwareTemporalFilter<PointT>::persistenceScans () const
{
  return static_cast<std::uint32_t> (std::max (1.0, std::ceil (tau_persist_ * sensor_.scan_rate - 1e-9)));
}

template <typename PointT> double
arcfilter::RangeAwareTemporalFilter<PointT>::weakThreshold (double rho) const
{
  if (!(weak_reference_range_ > 0.0))
    return weak_intensity_;
  const double q = weak_reference_range_ / std::max (rho, 1e-3);
  return weak_intensity_ * q * q;
}

template <typename PointT> int
arcfilter::RangeAwareTemporalFilter<PointT>::weakSupport (double rho) const
{
  // Returns of one ring within R(rho) on one side of a point: what the end of a scan line has.
  const double step = std::max (rho, 1e-3) * sensor_.azimuth_step;
  const double line = std::floor (supportRadius (rho) / step + 1e-9);
  return static_cast<int> (std::max (static_cast<double> (weak_k_), std::min (line, 1000.0)));
}

template <typename PointT> void
arcfilter::RangeAwareTemporalFilter<PointT>::reset ()
{
  scan_ = 0;
  voxel_slots_.clear ();
  voxel_count_ = 0;
  images_.clear ();
  track_.clear ();
}

template <typename PointT> bool
arcfilter::RangeAwareTemporalFilter<PointT>::onTrack (const Eigen::Vector3f &q, double tol, std::uint32_t window)
{
  const float L = static_cast<float> (track_reach_);
  const double L2 = track_reach_ * track_reach_, tol2 = tol * tol;
  auto first = std::lower_bound (track_.begin (), track_.end (), q.x () - L, [] (const TrackPoint &t, float x) { return t.x < x; });
  // Earlier returns within L of q but farther than tol (an arc's own earlier returns lie within
  // tol of it: a particle stays where it was born).
  std::vector<const TrackPoint *> &near = track_near_;
  near.clear ();
  for (auto it = first; it != track_.end () && it->x <= q.x () + L; ++it)
  {
    if (it->scan + window < scan_)
      continue;
    const double dx = it->x - q.x (), dy = it->y - q.y (), dz = it->z - q.z ();
    const double d2 = dx * dx + dy * dy + dz * dz;
    if (d2 <= L2 && d2 > tol2)
    {
      // Lone returns this dense (snow, spray, foliage, or R1 switched off) make tracks by chance,
      // and the pairs below would cost their count squared: R10 keeps nothing there.
      if (near.size () == kTrackMaxNear)
        return false;
      near.push_back (&*it);
    }
  }
  // Two of them from scans a < b that q continues at their pace: q = p_b + (p_b - p_a)(s - b)/(b - a).
  for (const TrackPoint *a : near)
    for (const TrackPoint *b : near)
    {
      if (!(a->scan < b->scan))
        continue;
      // Faster than 2 tol per scan: two returns of one point that stays put (an arc particle)
      // each wander by up to tol, so a slower pair may be one place seen twice.
      const double dx = b->x - a->x, dy = b->y - a->y, dz = b->z - a->z;
      const double gap = static_cast<double> (b->scan - a->scan);
      if (dx * dx + dy * dy + dz * dz <= 4.0 * tol2 * gap * gap)
        continue;
      const double k = static_cast<double> (scan_ - b->scan) / gap;
      const double ex = b->x + k * dx - q.x (), ey = b->y + k * dy - q.y (), ez = b->z + k * dz - q.z ();
      if (ex * ex + ey * ey + ez * ez <= tol2)
        return true;
    }
  return false;
}

template <typename PointT> std::size_t
arcfilter::RangeAwareTemporalFilter<PointT>::confirmedVoxels () const
{
  std::size_t n = 0;
  for (const auto &s : voxel_slots_)
    n += s.key != kNoVoxel && s.v.confirmed;
  return n;
}

template <typename PointT> typename arcfilter::RangeAwareTemporalFilter<PointT>::Voxel *
arcfilter::RangeAwareTemporalFilter<PointT>::findVoxel (std::uint64_t key)
{
  if (voxel_slots_.empty ())
    return nullptr;
  const std::size_t mask = voxel_slots_.size () - 1;
  for (std::size_t i = detail::ratfHash (key) & mask;; i = (i + 1) & mask)
  {
    VoxelSlot &s = voxel_slots_[i];
    if (s.key == key)
      return &s.v;
    if (s.key == kNoVoxel)
      return nullptr;
  }
}

template <typename PointT> void
arcfilter::RangeAwareTemporalFilter<PointT>::prefetchVoxelAhead (const pcl::Indices &todo,
                                                                 const std::vector<std::uint64_t> &keys,
                                                                 std::size_t j) const
{
  constexpr std::size_t kAhead = 8;
  if (j + kAhead >= todo.size () || voxel_slots_.empty ())
    return;
  const auto index = todo[j + kAhead];
  if (index >= 0 && static_cast<std::size_t> (index) < keys.size ())
    __builtin_prefetch (&voxel_slots_[detail::ratfHash (keys[index]) & (voxel_slots_.size () - 1)]);
}

template <typename PointT> void
arcfilter::RangeAwareTemporalFilter<PointT>::prepare (const PointCloud &cloud, Prepared &out) const
{
  const std::size_t n = cloud.size ();
  out.cloud = &cloud;
  out.size = n;
  out.cell = supportCell ();
  out.voxel = voxel_;
  out.support = support_;
  // The finite points of the whole scan: the support and the range image use all of them.
  out.ids.clear ();
  detail::reserveWithRoom (out.ids, n);
  for (std::size_t i = 0; i < n; ++i)
  {
    const PointT &p = cloud[i];
    if (std::isfinite (p.x) && std::isfinite (p.y) && std::isfinite (p.z))
      out.ids.push_back (static_cast<std::uint32_t> (i));
  }
  detail::reserveWithRoom (out.keys, n);
  out.keys.assign (n, 0);
  for (const auto i : out.ids)
  {
    const auto vi = voxelOf (cloud[i].getVector3fMap ());
    out.keys[i] = detail::ratfPack (vi[0], vi[1], vi[2]);
  }
  // R1's grid holds every finite return of the scan. Its cell is R at the arc reach, so one layer
  // of cells covers every return that R5 does not keep anyway (with R8 on, R8's radius at the
  // reach, kappa reach dE: one grid for both searches measured faster than a second grid of R8's
  // own, whose build cost more than all of R8's searches).
  out.grid.clear ();
  out.pos.clear ();
  if (support_ && !out.ids.empty ())
  {
    static_assert (sizeof (PointT) % sizeof (float) == 0, "the grid reads x, y, z at a float stride");
    out.grid.build (reinterpret_cast<const float *> (&cloud[0]), sizeof (PointT) / sizeof (float), out.ids.data (),
                    out.ids.size (), out.cell);
    detail::resizeWithRoom (out.pos, n);
    for (std::uint32_t t = 0; t < out.grid.size (); ++t)
      out.pos[out.grid.ids ()[t]] = t;
  }
}

template <typename PointT> typename arcfilter::RangeAwareTemporalFilter<PointT>::Voxel &
arcfilter::RangeAwareTemporalFilter<PointT>::voxelAt (std::uint64_t key)
{
  if (2 * (voxel_count_ + 1) > voxel_slots_.size ())
  {
    // Grow and rehash, load factor <= 1/2: linear probing stays short.
    std::vector<VoxelSlot> old (std::max<std::size_t> (1024, 2 * voxel_slots_.size ()), VoxelSlot{kNoVoxel, Voxel ()});
    old.swap (voxel_slots_);
    const std::size_t mask = voxel_slots_.size () - 1;
    for (const auto &s : old)
    {
      if (s.key == kNoVoxel)
        continue;
      std::size_t i = detail::ratfHash (s.key) & mask;
      while (voxel_slots_[i].key != kNoVoxel)
        i = (i + 1) & mask;
      voxel_slots_[i] = s;
    }
  }
  const std::size_t mask = voxel_slots_.size () - 1;
  for (std::size_t i = detail::ratfHash (key) & mask;; i = (i + 1) & mask)
  {
    VoxelSlot &s = voxel_slots_[i];
    if (s.key == key)
      return s.v;
    if (s.key == kNoVoxel)
    {
      s.key = key;
      ++voxel_count_;
      return s.v;
    }
  }
}

template <typename PointT> std::array<std::int64_t, 3>
arcfilter::RangeAwareTemporalFilter<PointT>::voxelOf (const Eigen::Vector3f &p) const
{
  return {static_cast<std::int64_t> (std::floor (p.x () / voxel_)), static_cast<std::int64_t> (std::floor (p.y () / voxel_)),
          static_cast<std::int64_t> (std::floor (p.z () / voxel_))};
}

template <typename PointT> int
arcfilter::RangeAwareTemporalFilter<PointT>::ringOf (const Eigen::Vector3f &d, const RangeImage &im) const
{
  // ring = lround((el - el_min) / dE), found among the ring boundaries in sin(el) so that no
  // arcsine is needed: el >= B <=> z >= sin(B) |d|. Rings beyond [-1, rings] see no pixel of
  // the image, so they collapse to -2 and rings + 1.
  const double n = std::sqrt (double (d.x ()) * d.x () + double (d.y ()) * d.y () + double (d.z ()) * d.z ());
  const double sz = double (d.z ()) / n;
  return static_cast<int> (std::upper_bound (im.ring_bounds.begin (), im.ring_bounds.end (), sz) -
                           im.ring_bounds.begin ()) - 2;
}

template <typename PointT> int
arcfilter::RangeAwareTemporalFilter<PointT>::columnOf (const Eigen::Vector3f &d, const RangeImage &im) const
{
  double az = std::atan2 (double (d.y ()), double (d.x ()));
  if (az < 0)
    az += 2 * M_PI;
  return static_cast<int> (std::lround (az / sensor_.azimuth_step)) % im.cols;
}

template <typename PointT> void
arcfilter::RangeAwareTemporalFilter<PointT>::buildImage (const std::vector<Eigen::Vector3f> &pts, RangeImage &im)
{
  // pts are in the sensor frame.
  im.cols = std::max (1, static_cast<int> (std::lround (2 * M_PI / sensor_.azimuth_step)));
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
  const double de = sensor_.elevation_step;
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
    Pixel &px = im.pixels[im.row_start[ring_scratch_[i]] + columnOf (p, im)];
    if (px.r == 0.f || r < px.r)  // keep the nearest return (conservative for "pass")
    {
      const Eigen::Vector3f d = p / r;
      px = Pixel{d.x (), d.y (), d.z (), r};
    }
  }
}

template <typename PointT> int
arcfilter::RangeAwareTemporalFilter<PointT>::freeSpaceVote (const RangeImage &im, const Eigen::Vector3f &pw) const
{
  if (im.rings == 0)
    return 0;
  const Eigen::Vector3f q = im.to_sensor * (pw - im.origin);
  const float rho = q.norm ();
  if (!(rho > 0.f))
    return 0;
  const Eigen::Vector3f d = q / rho;
  const double theta = sensor_.divergence / 2 + sensor_.aperture / rho;
  // Compare chords, not cosines: at milliradians a float dot product is 1 to within an ulp or
  // two, so "dot >= cos(theta)" held for every neighbouring beam.
  // 4 sin^2(theta / 2) by its series while theta is small (the next term is below 1e-10 of it).
  const double t2 = theta * theta;
  const double s2 = theta < 0.2 ? t2 * (1.0 - t2 / 12.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0)))
                                : 4.0 * std::sin (theta / 2) * std::sin (theta / 2);
  const float chord2 = static_cast<float> (s2);
  const double tol = supportRadius (rho);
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
  const int col = columnOf (d, im);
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

template <typename PointT> void
arcfilter::RangeAwareTemporalFilter<PointT>::freeSpaceVotes (const Eigen::Vector3f &pw, int &passes, int &hits) const
{
  passes = hits = 0;
  for (const auto &im : images_)
  {
    const int v = freeSpaceVote (im, pw);
    hits += v == 2;
    passes += v == 1;
  }
}

template <typename PointT> bool
arcfilter::RangeAwareTemporalFilter<PointT>::freeSpaceSays (const Eigen::Vector3f &pw, int min_passes,
                                                             bool any_hit_clears) const
{
  // The votes of the past scans, newest first, until the outcome is settled: most points of
  // real structure are hit again within a scan or two, and the remaining scans cannot change it.
  int passes = 0, hits = 0;
  std::size_t left = images_.size ();
  for (auto it = images_.rbegin (); it != images_.rend (); ++it)
  {
    const int v = freeSpaceVote (*it, pw);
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

template <typename PointT> void
arcfilter::RangeAwareTemporalFilter<PointT>::applyFilter (pcl::Indices &indices)
{
  indices.clear ();
  removed_indices_->clear ();
  // Only the last W scans vote (W may have changed), and none from before R4 was switched on.
  if (!free_space_)
    images_.clear ();
  while (images_.size () > window_)
    images_.pop_front ();
  const std::size_t n = input_->size ();
  detail::reserveWithRoom (reasons_, n);
  reasons_.assign (n, NonFinite);
  const Eigen::Vector3f origin = input_->sensor_origin_.template head<3> ();
  const Eigen::Matrix3f to_sensor = input_->sensor_orientation_.conjugate ().toRotationMatrix ();

  // What the scan alone gives: prepared ahead (see prepare()) or now.
  const std::shared_ptr<const Prepared> given = std::move (prepared_);
  const Prepared *pre = given.get ();
  if (!(pre && pre->cloud == input_.get () && pre->size == n && pre->cell == supportCell () && pre->voxel == voxel_ &&
        pre->support == support_))
  {
    prepare (*input_, own_);
    pre = &own_;
  }
  const std::vector<std::uint32_t> &ids = pre->ids;
  const VoxelGridIndex &support_grid = pre->grid;
  const std::vector<std::uint32_t> &support_pos = pre->pos;
  const std::vector<std::uint64_t> &keys = pre->keys;

  // R1: in-scan support within R(rho), looked up only for the returns that need it (most fall
  // in confirmed voxels). R7 raises the number of neighbours a weak return needs to K_w;
  // support 2 marks a return that R1 alone keeps.
  const bool weak = weak_on_ && intensity_valid_ && pcl::traits::has_intensity_v<PointT>;
  auto supportOf = [&] (pcl::index_t index) -> std::uint8_t {
    if (!support_)
      return 0;
    const PointT &p = (*input_)[index];
    const double rho = (p.getVector3fMap () - origin).norm ();
    const double R = supportRadius (rho);
    const float R2 = static_cast<float> (R * R);
    const double weak_below = weak ? weakThreshold (rho) : 0.0;  // neighbours are within R of rho
    const bool is_weak = weak && detail::ratfIntensity (p) < weak_below;
    const int need = is_weak ? std::max (k_, weakSupport (rho)) : k_;
    int found = 0;
    bool beside_surface = false;  // a weak return with a full-strength neighbour
    auto done = [&] { return found >= need || (beside_surface && found >= k_); };
    if (!done ())
      support_grid.forEachNear (support_pos[index], static_cast<double> (R2), [&] (std::uint32_t j) {
        ++found;
        beside_surface = beside_surface ||
                         (is_weak && !(detail::ratfIntensity ((*input_)[support_grid.ids ()[j]]) < weak_below));
        return done ();
      });
    return done () ? 1 : (found >= k_ ? 2 : 0);
  };

  // R8: support from the neighbouring beams of the sensor's grid, for a return that R1 left
  // unsupported (and R7 does not call weak). Directions are compared in the sensor frame, where
  // the rings are cones about z. It searches R1's grid.
  const double ring_gate = kappa_ * sensor_.elevation_step;       // times rho: the 3D gate
  // Window: |d elevation| <= 1.5 dE, |d azimuth| <= kappa dA, tested as sines of the angle
  // differences (no arcus function per candidate; both windows are below 90 deg).
  const double sin_el = std::sin (std::min (M_PI / 2, 1.5 * sensor_.elevation_step));
  const double sin_az = std::sin (std::min (M_PI / 2, kappa_ * sensor_.azimuth_step));
  auto acrossRings = [&] (pcl::index_t index) -> bool {
    const PointT &p = (*input_)[index];
    const Eigen::Vector3f pw = p.getVector3fMap ();
    const double rho = (pw - origin).norm ();
    const double G = std::max (r_min_, ring_gate * rho);
    const Eigen::Vector3d u = (to_sensor * (pw - origin)).template cast<double> ();
    const double hu = std::hypot (u.x (), u.y ()), nu = u.norm ();
    int found = 0;
    support_grid.forEachNear (support_pos[index], G * G, [&] (std::uint32_t j) {
      const Eigen::Vector3d v = (to_sensor * ((*input_)[support_grid.ids ()[j]].getVector3fMap () - origin)).template cast<double> ();
      const double hv = std::hypot (v.x (), v.y ()), nv = v.norm ();
      // sin(el_v - el_u) |u| |v| = z_v h_u - h_v z_u, cos: h_u h_v + z_u z_v; sin(az_v - az_u) h_u h_v
      // = cross_z, cos: the horizontal dot product.
      const bool in_ring = hu * hv + u.z () * v.z () > 0.0 && std::fabs (v.z () * hu - hv * u.z ()) <= sin_el * nu * nv;
      const double cross = u.x () * v.y () - u.y () * v.x (), dot = u.x () * v.x () + u.y () * v.y ();
      const bool in_column = dot > 0.0 && std::fabs (cross) <= sin_az * hu * hv;
      found += in_ring && in_column;
      return found >= k_;
    });
    return found >= k_;
  };

  // R9: a return within G dA of the ray and kappa rho phi of the point, phi the angle between them.
  const double max_phi = std::min (M_PI / 2, gap_steps_ * sensor_.azimuth_step), cos_max_phi = std::cos (max_phi);
  auto acrossGap = [&] (pcl::index_t index) -> bool {
    const Eigen::Vector3f pw = (*input_)[index].getVector3fMap ();
    const double rho = (pw - origin).norm ();
    const double reach = std::max (r_min_, kappa_ * rho * max_phi);
    const Eigen::Vector3d u = ((pw - origin).template cast<double> ()) / rho;
    int found = 0;
    support_grid.forEachNear (support_pos[index], reach * reach, [&] (std::uint32_t j) {
      const std::uint32_t id = support_grid.ids ()[j];
      if (static_cast<pcl::index_t> (id) == index)
        return false;
      const Eigen::Vector3f qw = (*input_)[id].getVector3fMap ();
      const Eigen::Vector3d v = (qw - origin).template cast<double> ();
      const double c = u.dot (v) / v.norm ();
      if (!(c >= cos_max_phi))
        return false;
      const double lim = kappa_ * rho * std::max (std::acos (std::min (1.0, c)), sensor_.azimuth_step);
      found += static_cast<double> ((qw - pw).squaredNorm ()) <= lim * lim;
      return found >= k_;
    });
    return found >= k_;
  };

  // Distance from c to [lo, hi] along one axis.
  auto axisGap = [] (double c, double lo, double hi) { return c < lo ? lo - c : (c > hi ? c - hi : 0.0); };
  // Whether a voxel of the 27 around pw within box distance sqrt(D2) of it satisfies pred.
  auto voxelNear = [&] (const Eigen::Vector3f &pw, double D2, auto pred) -> bool {
    const auto vi = voxelOf (pw);
    auto gap = [&] (float v, std::int64_t i) {
      const double lo = static_cast<double> (i) * voxel_;
      return axisGap (v, lo, lo + voxel_);
    };
    for (std::int64_t dx = -1; dx <= 1; ++dx)
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        for (std::int64_t dz = -1; dz <= 1; ++dz)
        {
          const double gx = gap (pw.x (), vi[0] + dx), gy = gap (pw.y (), vi[1] + dy), gz = gap (pw.z (), vi[2] + dz);
          if (gx * gx + gy * gy + gz * gz > D2)
            continue;
          const Voxel *v = findVoxel (detail::ratfPack (vi[0] + dx, vi[1] + dy, vi[2] + dz));
          if (v && pred (*v))
            return true;
        }
    return false;
  };

  // Decisions.
  const std::uint32_t P = persistenceScans ();
  const std::uint32_t forget = static_cast<std::uint32_t> (std::ceil (tau_forget_ * sensor_.scan_rate));
  // Squared distance from p to the box of the returns observed in v (R3 across faces, R6).
  auto boxDistance2 = [&] (const Eigen::Vector3f &p, const Voxel &v) {
    double d2 = 0.0;
    for (int a = 0; a < 3; ++a)
    {
      const double g = axisGap (p[a], v.lo[a], v.hi[a]);
      d2 += g * g;
    }
    return d2;
  };
  // R6's shape test: along the two thinnest principal axes of v's returns, p lies within C sigma
  // + tol of their mean. The longest axis is free: a wire or an edge goes on past what was seen.
  auto onShape = [&] (const Eigen::Vector3f &p, const Voxel &v, double tol) {
    if (!map_shape_ || v.n < 4)  // up to three returns are coplanar whatever they hit
      return true;
    const float s = 1.f / static_cast<float> (v.n);
    Eigen::Matrix3f c;
    c << v.m2[0], v.m2[1], v.m2[2], v.m2[1], v.m2[3], v.m2[4], v.m2[2], v.m2[4], v.m2[5];
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> es (c * s);
    const Eigen::Vector3f d = es.eigenvectors ().transpose () * (p - Eigen::Vector3f (v.mean[0], v.mean[1], v.mean[2]));
    for (int a = 0; a < 2; ++a)  // eigenvalues ascending
      if (std::abs (d[a]) > shape_sigmas_ * std::sqrt (std::max (0.f, es.eigenvalues ()[a])) + tol)
        return false;
    return true;
  };
  // R3: a voxel whose first observation is P scans old and not forgotten.
  auto oldEnough = [&] (const Voxel &v) { return v.seen && v.last + forget >= scan_ && scan_ >= v.first + P; };
  // Each lookup's slot is fetched a few points ahead: the probe's cache miss was a quarter of the
  // decisions' time.
  const pcl::Indices &todo = *indices_;
  for (std::size_t j = 0; j < todo.size (); ++j)
  {
    prefetchVoxelAhead (todo, keys, j);
    const auto index = todo[j];
    if (index < 0 || static_cast<std::size_t> (index) >= n)
      continue;
    const PointT &p = (*input_)[index];
    if (!(std::isfinite (p.x) && std::isfinite (p.y) && std::isfinite (p.z)))
      continue;
    const Eigen::Vector3f pw = p.getVector3fMap ();
    const std::uint64_t k = keys[index];
    Voxel *const voxel = findVoxel (k);  // no insertion before the map update: stays valid
    const bool known = voxel != nullptr;
    bool confirmed = known && voxel->confirmed && persistence_;
    std::uint8_t reason = Unsupported, support = 0;
    if (confirmed)
    {
      reason = Persistent;
      if (free_space_)
      {
        if (freeSpaceSays (pw, 3, true))  // passes >= 3 and no hit
        {
          voxel->confirmed = false;
          reason = Revoked;
        }
      }
    }
    else
    {
      // The range and R(rho), the sampling step that R6, R3 across faces and R10 allow.
      const double rho = (pw - origin).norm (), tol = supportRadius (rho);
      if (confirmation_ && known && oldEnough (*voxel))
        reason = Confirmed;
      else if ((reach_on_ && rho > reach_) || (support = supportOf (index)) == 1)
      {
        // R5 first: beyond the reach the return is kept whatever its support, and far returns
        // have the widest R(rho), the costliest search.
        reason = support == 1 ? Supported : BeyondReach;
        if (free_space_)
        {
          if (freeSpaceSays (pw, 2, false))  // passes >= 2 and passes > hits
            reason = Vetoed;
        }
      }
      else if (map_support_)
      {
        // R6: a confirmed voxel whose returns lie within r_v of the point (box distance; of the 27
        // voxels around it, those whose cells are that near).
        const double D2 = voxel_ * voxel_;
        if (voxelNear (pw, D2, [&] (const Voxel &v) { return v.confirmed && boxDistance2 (pw, v) <= D2 && onShape (pw, v, tol); }))
          reason = Adjacent;
      }
      // R8 and R9 are in-scan support: only with R1 on, vetoed by R4 as R1's support is, and not
      // for a return R7 calls weak (it needs a surface within R(rho), not a beam's neighbour).
      auto bridgeable = [&] {
        return support_ && support != 2 && !(weak && detail::ratfIntensity (p) < weakThreshold (rho));
      };
      auto keepInScan = [&] (std::uint8_t r) {
        reason = free_space_ && freeSpaceSays (pw, 2, false) ? static_cast<std::uint8_t> (Vetoed) : r;
      };
      // R8 after R6: both keep, and R6 costs 27 lookups where R8 searches kappa rho dE.
      if (reason == Unsupported && ring_support_ && bridgeable () && acrossRings (index))
        keepInScan (AcrossRings);
      // R3 across voxel faces after R1-R8 but before R9: it costs 27 lookups, and only returns no
      // other rule keeps need it. A pending voxel P scans old, not forgotten, whose returns lie
      // within R(rho) of the point: the sampling step a static return wanders by.
      if (reason == Unsupported && confirmation_)
      {
        const double T2 = tol * tol;
        if (voxelNear (pw, T2, [&] (const Voxel &v) { return oldEnough (v) && boxDistance2 (pw, v) <= T2; }))
          reason = Confirmed;
      }
      if (reason == Unsupported && gap_support_ && bridgeable () && acrossGap (index))
        keepInScan (AcrossGap);
      // R10 last: it searches the lone returns of P scans.
      if (reason == Unsupported && track_support_ && onTrack (pw, tol, P))
        reason = AlongTrack;
      if (reason == Unsupported && support == 2)
        reason = Weak;  // diagnostics: R1 alone would have kept it
    }
    reasons_[index] = reason;
  }

  // Map update after all decisions of the scan (a scan never confirms its own voxels).
  for (std::size_t j = 0; j < todo.size (); ++j)
  {
    prefetchVoxelAhead (todo, keys, j);
    const auto index = todo[j];
    if (index < 0 || static_cast<std::size_t> (index) >= n || reasons_[index] == NonFinite)
      continue;
    const auto r = reasons_[index];
    if (r == Vetoed || r == Revoked)
      continue;  // free-space evidence: this observation neither starts nor extends persistence
    Voxel &v = voxelAt (keys[index]);
    const PointT &q = (*input_)[index];
    const float c[3] = {q.x, q.y, q.z};
    if (!v.seen || (!v.confirmed && v.last + forget < scan_))
    {
      v.first = scan_;
      std::copy (c, c + 3, v.lo);  // a forgotten observation leaves the box too
      std::copy (c, c + 3, v.hi);
      v.n = 0;
      std::fill (v.mean, v.mean + 3, 0.f);
      std::fill (v.m2, v.m2 + 6, 0.f);
    }
    v.seen = true;
    v.last = scan_;
    if (r == Confirmed)
      v.confirmed = true;
    float before[3], after[3];
    ++v.n;
    for (int a = 0; a < 3; ++a)
    {
      v.lo[a] = std::min (v.lo[a], c[a]);
      v.hi[a] = std::max (v.hi[a], c[a]);
      before[a] = c[a] - v.mean[a];
      v.mean[a] += before[a] / static_cast<float> (v.n);
      after[a] = c[a] - v.mean[a];
    }
    v.m2[0] += before[0] * after[0];
    v.m2[1] += before[0] * after[1];
    v.m2[2] += before[0] * after[2];
    v.m2[3] += before[1] * after[1];
    v.m2[4] += before[1] * after[2];
    v.m2[5] += before[2] * after[2];
  }

  // R10's store: this scan's lone returns join, those older than P scans leave.
  if (track_support_)
  {
    track_scratch_.clear ();
    for (const auto &t : track_)
      if (t.scan + P > scan_)
        track_scratch_.push_back (t);
    const std::size_t old = track_scratch_.size ();
    for (const auto index : todo)
    {
      if (index < 0 || static_cast<std::size_t> (index) >= n)
        continue;
      const auto r = reasons_[index];
      if (r == Unsupported || r == Adjacent || r == Weak || r == AcrossRings || r == AcrossGap || r == AlongTrack)
      {
        const PointT &q = (*input_)[index];
        track_scratch_.push_back ({q.x, q.y, q.z, scan_});
      }
    }
    auto byX = [] (const TrackPoint &a, const TrackPoint &b) { return a.x < b.x; };
    std::sort (track_scratch_.begin () + old, track_scratch_.end (), byX);
    std::inplace_merge (track_scratch_.begin (), track_scratch_.begin () + old, track_scratch_.end (), byX);
    track_.swap (track_scratch_);
  }

  // Output.
  indices.reserve (indices_->size ());
  for (const auto index : *indices_)
  {
    bool keep = false;
    if (index >= 0 && static_cast<std::size_t> (index) < n && reasons_[index] != NonFinite)
    {
      const auto r = reasons_[index];
      keep = keeps (r) != negative_;
    }
    if (keep)
      indices.push_back (index);
    else if (extract_removed_indices_)
      removed_indices_->push_back (index);
  }

  // Store this scan as a range image for later scans.
  if (free_space_ && window_ > 0)
  {
    local_.clear ();
    for (auto i : ids)
      local_.push_back (to_sensor * ((*input_)[i].getVector3fMap () - origin));
    // The image that leaves the window lends its storage to the new one: a KITTI-size image is
    // megabytes, and a fresh one per scan went to page faults.
    RangeImage im;
    if (images_.size () >= window_)
    {
      im = std::move (images_.front ());
      images_.pop_front ();
    }
    im.to_sensor = to_sensor;
    im.origin = origin;
    buildImage (local_, im);
    images_.push_back (std::move (im));
    while (images_.size () > window_)
      images_.pop_front ();
  }
  ++scan_;
}

#define ARCFILTER_INSTANTIATE_RangeAwareTemporalFilter(T) template class PCL_EXPORTS arcfilter::RangeAwareTemporalFilter<T>;
