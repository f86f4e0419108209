#pragma once

#include <arcfilter/impl/grow.hpp>
#include <arcfilter/filters/range_aware_temporal_filter.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include <pcl/type_traits.h>

namespace arcfilter
{
  namespace detail
  {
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
  map_.clear ();
  free_space_veto_.clear ();
  tracks_.clear ();
  mounts_.clear ();
}

template <typename PointT> std::size_t
arcfilter::RangeAwareTemporalFilter<PointT>::confirmedVoxels () const
{
  return map_.confirmed ();
}

template <typename PointT> void
arcfilter::RangeAwareTemporalFilter<PointT>::prefetchVoxelAhead (const pcl::Indices &todo,
                                                                 const std::vector<std::uint64_t> &keys,
                                                                 std::size_t j) const
{
  constexpr std::size_t kAhead = 8;
  if (j + kAhead >= todo.size ())
    return;
  const auto index = todo[j + kAhead];
  if (index >= 0 && static_cast<std::size_t> (index) < keys.size ())
    map_.prefetch (keys[index]);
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
  // Written by place, not pushed: a push per point is a call where the compiler does not inline it.
  detail::resizeWithRoom (out.ids, n);
  std::size_t m = 0;
  for (std::size_t i = 0; i < n; ++i)
  {
    const PointT &p = cloud[i];
    if (std::isfinite (p.x) && std::isfinite (p.y) && std::isfinite (p.z))
      out.ids[m++] = static_cast<std::uint32_t> (i);
  }
  out.ids.resize (m);
  detail::reserveWithRoom (out.keys, n);
  out.keys.assign (n, 0);
  for (const auto i : out.ids)
  {
    out.keys[i] = ratf::VoxelMap::keyOf (cloud[i].getVector3fMap (), voxel_);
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

template <typename PointT> arcfilter::ratf::FreeSpaceVeto::Geometry
arcfilter::RangeAwareTemporalFilter<PointT>::freeSpaceGeometry () const
{
  ratf::FreeSpaceVeto::Geometry g;
  g.azimuth_step = sensor_.azimuth_step;
  g.elevation_step = sensor_.elevation_step;
  g.divergence = sensor_.divergence;
  g.aperture = sensor_.aperture;
  g.kappa = kappa_;
  g.r_min = r_min_;
  return g;
}

template <typename PointT> void
arcfilter::RangeAwareTemporalFilter<PointT>::freeSpaceVotes (const Eigen::Vector3f &pw, int &passes, int &hits) const
{
  free_space_veto_.votes (freeSpaceGeometry (), pw, passes, hits);
}

// Inlined into the decision loop, which calls it for most returns of a scan: as a call it cost
// 4 % more instructions there (callgrind, KITTI frames).
template <typename PointT> __attribute__ ((always_inline)) inline std::uint8_t
arcfilter::RangeAwareTemporalFilter<PointT>::inScanSupport (const ScanView &sv, pcl::index_t index) const
{
  if (!support_)
    return 0;
  const PointT &p = (*input_)[index];
  const double rho = (p.getVector3fMap () - sv.origin).norm ();
  const double R = supportRadius (rho);
  const float R2 = static_cast<float> (R * R);
  const double weak_below = sv.weak ? weakThreshold (rho) : 0.0;  // neighbours are within R of rho
  const bool is_weak = sv.weak && detail::ratfIntensity (p) < weak_below;
  const int need = is_weak ? std::max (k_, weakSupport (rho)) : k_;
  int found = 0;
  bool beside_surface = false;  // a weak return with a full-strength neighbour
  auto done = [&] { return found >= need || (beside_surface && found >= k_); };
  if (!done ())
    sv.grid->forEachNear ((*sv.pos)[index], static_cast<double> (R2), [&] (std::uint32_t j) {
      ++found;
      beside_surface = beside_surface ||
                       (is_weak && !(detail::ratfIntensity ((*input_)[sv.grid->ids ()[j]]) < weak_below));
      return done ();
    });
  return done () ? 1 : (found >= k_ ? 2 : 0);
}

template <typename PointT> std::pair<double, double>
arcfilter::RangeAwareTemporalFilter<PointT>::ringWindow (const ScanView &sv, const Eigen::Vector3d &u) const
{
  if (ring_windows_.empty ())
    return {sv.ring_gate, sv.sin_el};
  // The entry nearest the return's elevation, found by its sine (no arcus function per return).
  const auto k = std::upper_bound (ring_bounds_.begin (), ring_bounds_.end (), u.z () / u.norm ()) - ring_bounds_.begin ();
  return ring_windows_[k];
}

template <typename PointT> bool
arcfilter::RangeAwareTemporalFilter<PointT>::inRingWindow (const Eigen::Vector3d &u, double hu, double nu,
                                                           const Eigen::Vector3d &v, double hv, double sin_el,
                                                           double sin_min)
{
  // cos(el_v - el_u) |u| |v| = h_u h_v + z_u z_v.
  const double s = std::fabs (elevationSine (u, hu, v, hv)), scale = nu * v.norm ();
  return hu * hv + u.z () * v.z () > 0.0 && s <= sin_el * scale && s >= sin_min * scale;
}

template <typename PointT> bool
arcfilter::RangeAwareTemporalFilter<PointT>::acrossRings (const ScanView &sv, pcl::index_t index) const
{
  const PointT &p = (*input_)[index];
  const Eigen::Vector3f pw = p.getVector3fMap ();
  const double rho = (pw - sv.origin).norm ();
  const Eigen::Vector3d u = spinFrame (sv, pw);
  const double hu = std::hypot (u.x (), u.y ()), nu = u.norm ();
  const auto [ring_gate, sin_el] = ringWindow (sv, u);
  const double G = std::max (r_min_, ring_gate * rho);
  int found = 0;
  WireCrossings side;
  sv.grid->forEachNear ((*sv.pos)[index], G * G, [&] (std::uint32_t j) {
    const Eigen::Vector3d v = spinFrame (sv, (*input_)[sv.grid->ids ()[j]].getVector3fMap ());
    const double hv = std::hypot (v.x (), v.y ());
    // Another ring only: a return of the point's own ring (its elevation within half an azimuth
    // step, beyond its jitter, as the sensor geometry tells rings apart) is R1's to judge, or R9's
    // seen edge-on. A ring whose neighbour is far (a VLP-32C's lowest, 9.4 deg from the next) has
    // a gate of metres, which its own returns behind a particle would otherwise pass.
    const bool in_ring = inRingWindow (u, hu, nu, v, hv, sin_el, sv.sin_half_az);
    const bool in_column = inColumn (u, hu, v, hv, sv.sin_az);
    found += in_ring && in_column;
    if (in_ring && !in_column && side.n < side.at.size ())
      side.at[side.n++] = {v, j, elevationSine (u, hu, v, hv) > 0.0};
    return found >= k_;
  });
  return found >= k_ || (k_ <= 2 && alongWire (sv, u, rho, side));
}

template <typename PointT> bool
arcfilter::RangeAwareTemporalFilter<PointT>::wireTriple (const Eigen::Vector3d &a, const Eigen::Vector3d &b,
                                                         const Eigen::Vector3d &c, double tube, double gap)
{
  const Eigen::Vector3d d = c - a, w = b - a;
  const double t = w.dot (d) / d.squaredNorm ();
  return t >= 1.0 / 3.0 && t <= 2.0 / 3.0 && (w - t * d).squaredNorm () <= tube * tube && w.squaredNorm () >= gap * gap &&
         (c - b).squaredNorm () >= gap * gap;
}

template <typename PointT> bool
arcfilter::RangeAwareTemporalFilter<PointT>::between (const WireCrossings &side, const Eigen::Vector3d &b, double tube,
                                                      double gap, Eigen::Vector3d *below, Eigen::Vector3d *above)
{
  for (std::size_t i = 0; i < side.n; ++i)
    for (std::size_t k = 0; k < side.n; ++k)
      if (side.at[i].above && !side.at[k].above && wireTriple (side.at[k].v, b, side.at[i].v, tube, gap))
      {
        if (below)
          *below = side.at[k].v;
        if (above)
          *above = side.at[i].v;
        return true;
      }
  return false;
}

template <typename PointT> bool
arcfilter::RangeAwareTemporalFilter<PointT>::alongWire (const ScanView &sv, const Eigen::Vector3d &u, double rho,
                                                        const WireCrossings &side) const
{
  // A wire at angle a to the scan lines crosses the adjacent ring rho dE / sin(a) along it and
  // dE / tan(a) aside in azimuth, beyond kappa dA once a is below 73 deg on a VLP-16: outside R8's
  // column, but on the wire's line, as is the crossing of the ring after (wireTriple). An arc
  // particle beside a wire or in front of a surface lies 0.5 m or more off the line through two
  // of their returns.
  const double tube = wireTube (rho), gap = 2.0 * supportRadius (rho);
  // The point between the crossings of the rings above and below it.
  if (between (side, u, tube, gap))
    return true;
  // The point at the end of the crossings in view: the crossing of the next ring on past the
  // adjacent one, in that ring's window.
  for (std::size_t a = 0; a < side.n; ++a)
  {
    const WireCrossing &c = side.at[a];
    const double hc = std::hypot (c.v.x (), c.v.y ()), nc = c.v.norm ();
    const double sin_c = ringWindow (sv, c.v).second;
    const double reach = 2.0 * (c.v - u).norm ();
    if (sv.grid->forEachNear (c.j, reach * reach, [&] (std::uint32_t j) {
          const Eigen::Vector3d q = spinFrame (sv, (*input_)[sv.grid->ids ()[j]].getVector3fMap ());
          const double hq = std::hypot (q.x (), q.y ());
          return (elevationSine (c.v, hc, q, hq) > 0.0) == c.above && inRingWindow (c.v, hc, nc, q, hq, sin_c, sv.sin_half_az) &&
                 wireTriple (u, c.v, q, tube, gap);
        }))
      return true;
  }
  return false;
}

template <typename PointT> bool
arcfilter::RangeAwareTemporalFilter<PointT>::wireCrossing (const ScanView &sv, std::uint32_t slot, const Eigen::Vector3d &q,
                                                           Eigen::Vector3d &a, Eigen::Vector3d &c) const
{
  const double hq = std::hypot (q.x (), q.y ()), nq = q.norm ();
  const auto [gate, sin_el] = ringWindow (sv, q);
  const double G = std::max (r_min_, gate * nq), R = supportRadius (nq);
  // A wire's crossing of a ring is one or two firings wide: its width and the footprint, 3 mrad,
  // stay below two azimuth steps beyond a few metres. Two others of its ring within R(rho) are
  // a surface, or structure wider than a wire.
  int along = 0;
  WireCrossings side;
  sv.grid->forEachNear (slot, G * G, [&] (std::uint32_t j) {
    const Eigen::Vector3d v = spinFrame (sv, (*input_)[sv.grid->ids ()[j]].getVector3fMap ());
    const double hv = std::hypot (v.x (), v.y ());
    if (inRingWindow (q, hq, nq, v, hv, sv.sin_half_az))
    {
      along += (v - q).squaredNorm () <= R * R;
      return along >= 2;
    }
    if (side.n < side.at.size () && inRingWindow (q, hq, nq, v, hv, sin_el, sv.sin_half_az))
      side.at[side.n++] = {v, j, elevationSine (q, hq, v, hv) > 0.0};
    return false;
  });
  if (along >= 2)
    return false;
  return between (side, q, wireTube (nq), 2.0 * R, &a, &c);
}

template <typename PointT> bool
arcfilter::RangeAwareTemporalFilter<PointT>::acrossGap (const ScanView &sv, pcl::index_t index) const
{
  const Eigen::Vector3f pw = (*input_)[index].getVector3fMap ();
  const double rho = (pw - sv.origin).norm ();
  const double reach = std::max (r_min_, kappa_ * rho * sv.max_phi);
  const Eigen::Vector3d u = ((pw - sv.origin).template cast<double> ()) / rho;
  const double across = wireTube (rho);
  // With rings: the return in the spin frame and R8's window at its elevation, for neighbours
  // seen edge-on (below).
  Eigen::Vector3d us = Eigen::Vector3d::Zero ();
  double hu = 0.0, sin_el = 0.0;
  if (sensor_.rings)
  {
    us = spinFrame (sv, pw);
    hu = std::hypot (us.x (), us.y ());
    sin_el = ringWindow (sv, us).second;
  }
  int found = 0, edge_on = 0;
  // Without rings, a particle floating in front of a surface has every return of its disc behind
  // it: the rays beside it end on the surface. A surface through the point has returns of its own
  // at the point's depth, or nearer on one side; one of them, within half R(rho) deeper, must be
  // among the supporters. Along a ring the cone holds the ring's few returns, and the edge-on
  // form's two sides tell a particle from a surface.
  bool side_deeper[2] = {false, false}, nearer = false, level = sensor_.rings;
  ratf::DiscPlane plane;
  const double level_depth = rho + 0.5 * supportRadius (rho);
  // A return in a confirmed voxel whose returns lie on a line supports only a point on that line,
  // and so does a wire's crossing of its ring seen in this scan (wireCrossing).
  auto offWire = [&] (std::uint32_t id, std::uint32_t slot, const Eigen::Vector3d &qs) {
    const ratf::VoxelMap::Voxel *const w = map_.find ((*sv.keys)[id]);
    if (w && w->confirmed && ratf::VoxelMap::offLine (pw, *w, shape_sigmas_, across))
      return true;
    Eigen::Vector3d a, c;
    if (!(sensor_.rings && wireCrossing (sv, slot, qs, a, c)))
      return false;
    const Eigen::Vector3d d = c - a, w_p = us - a;
    return (w_p - (w_p.dot (d) / d.squaredNorm ()) * d).squaredNorm () > across * across;
  };
  sv.grid->forEachNear ((*sv.pos)[index], reach * reach, [&] (std::uint32_t j) {
    const std::uint32_t id = sv.grid->ids ()[j];
    if (static_cast<pcl::index_t> (id) == index)
      return false;
    const Eigen::Vector3f qw = (*input_)[id].getVector3fMap ();
    const Eigen::Vector3d v = (qw - sv.origin).template cast<double> ();
    const double c = u.dot (v) / v.norm ();
    if (!(c >= sv.cos_max_phi))
      return false;
    const double phi = std::max (std::acos (std::min (1.0, c)), sensor_.azimuth_step);
    const double lim = kappa_ * rho * phi;
    // Without rings the cone is a disc holding about pi G^2 returns, not the 2 G of a ring, so it
    // nearly always reaches what lies behind a particle, and the rays beside a particle in free air
    // end behind it. A return behind the point supports it only as a surface that faces the sensor
    // within 45 deg (deeper by at most the rho phi across); one in front passes R1's bound.
    const bool facing = sensor_.rings || v.norm () - rho <= rho * phi;
    const bool bridged = facing && static_cast<double> ((qw - pw).squaredNorm ()) <= lim * lim;
    // Along its own and the adjacent rings (R8's window), a return of a surface seen edge-on has
    // its neighbours spread in depth by rho dA tan(incidence) a step, beyond R1's bound past
    // 70.5 deg (11 rho dA at 85 deg): ground and walls far out, the side of a car, an edge and the
    // mixed pixel beside it. The search's reach, kappa rho G dA, bounds them.
    Eigen::Vector3d vs = Eigen::Vector3d::Zero ();
    bool edge = false;
    if (!bridged && sensor_.rings)
    {
      vs = spinFrame (sv, qw);
      edge = inRingWindow (us, hu, rho, vs, std::hypot (vs.x (), vs.y ()), sin_el);
    }
    // Nor is a wire a surface between the two: a return of a confirmed voxel whose returns lie on
    // a line supports only a point on that line, within the tube of R6 along a wire. Below a
    // conductor seen from above the conductor's returns are what the disc reaches; along a ring,
    // the conductor's crossing of the ring beside a particle.
    if (!(bridged || edge))
      return false;
    if (bridged && sensor_.rings)
      vs = spinFrame (sv, qw);  // an edge-on candidate has it already
    if (offWire (id, j, vs))
      return false;
    if (edge)
    {
      ++edge_on;
      const bool deeper = v.norm () > rho;
      nearer = nearer || !deeper;
      side_deeper[us.x () * vs.y () - us.y () * vs.x () > 0.0 ? 1 : 0] |= deeper;
      return false;
    }
    ++found;
    level = level || v.norm () <= level_depth;
    if (sensor_.rings)
      return found >= k_ && level;
    plane.add ((qw - pw).template cast<double> ());
    return false;
  });
  // Without rings, the disc shows the surface behind a particle: a particle floats in front of
  // the plane of its supporters, by more than their own spread off it (R6's C sigma) and half
  // R(rho), where a return of that surface lies on it.
  if (!sensor_.rings && found >= k_ && level &&
      plane.inFront ((sv.origin - pw).template cast<double> (), shape_sigmas_, 0.5 * supportRadius (rho)))
    return false;
  // A particle in front of a surface has the surface deeper on both sides of it along the ring;
  // a surface seen edge-on passes through the return (nearer on one side), or ends at it.
  return (found >= k_ && level) || (edge_on >= k_ && (nearer || !(side_deeper[0] && side_deeper[1])));
}

template <typename PointT> bool
arcfilter::RangeAwareTemporalFilter<PointT>::inShadow (const ScanView &sv, pcl::index_t index) const
{
  const Eigen::Vector3f pw = (*input_)[index].getVector3fMap ();
  const double rho = (pw - sv.origin).norm (), nearer = rho - 2.0 * supportRadius (rho);
  const Eigen::Vector3d u = spinFrame (sv, pw);
  const double hu = std::hypot (u.x (), u.y ());
  const double sin_el = ringWindow (sv, u).second;
  bool side[2] = {false, false};
  return shadows_.forEachAtAzimuth (u, [&] (const Eigen::Vector3f &f) {
    const Eigen::Vector3d v = f.cast<double> ();
    const double nv = v.norm ();
    if (!(nv < nearer))
      return false;
    // The firing at the point's azimuth, within half a step, on an adjacent ring.
    const double hv = std::hypot (v.x (), v.y ());
    if (!inColumn (u, hu, v, hv, sv.sin_half_az) || !inRingWindow (u, hu, rho, v, hv, sin_el, sv.sin_half_az))
      return false;
    side[elevationSine (u, hu, v, hv) > 0.0] = true;
    return side[0] && side[1];
  });
}

template <typename PointT> void
arcfilter::RangeAwareTemporalFilter<PointT>::applyFilter (pcl::Indices &indices)
{
  indices.clear ();
  removed_indices_->clear ();
  if (!temporal_)
    reset ();
  // Only the last W scans vote (W may have changed), and none from before R4 was switched on.
  // R4 and R8 walk rings: a pattern without them has none.
  const bool free_space = free_space_ && sensor_.rings, ring_support = ring_support_ && sensor_.rings;
  if (!free_space)
    free_space_veto_.clear ();
  free_space_veto_.trim (window_);
  const ratf::FreeSpaceVeto::Geometry fsg = freeSpaceGeometry ();
  const std::size_t n = input_->size ();
  detail::reserveWithRoom (reasons_, n);
  reasons_.assign (n, NonFinite);

  // What the scan alone gives: prepared ahead (see prepare()) or now.
  const std::shared_ptr<const Prepared> given = std::move (prepared_);
  const Prepared *pre = given.get ();
  if (!(pre && pre->cloud == input_.get () && pre->size == n && pre->cell == supportCell () && pre->voxel == voxel_ &&
        pre->support == support_))
  {
    prepare (*input_, own_);
    pre = &own_;
  }
  const std::vector<std::uint64_t> &keys = pre->keys;

  ScanView sv;
  sv.origin = input_->sensor_origin_.template head<3> ();
  sv.to_frame = input_->sensor_orientation_.conjugate ().toRotationMatrix ();
  // Into the spin frame: the sensor's own frame turned so that its spin axis is z (a no-op for a
  // sensor whose frame is its spin frame, as most drivers give it).
  sv.to_sensor = Eigen::Quaternionf::FromTwoVectors (sensor_.spin_axis.template cast<float> (), Eigen::Vector3f::UnitZ ())
                   .toRotationMatrix () * sv.to_frame;
  sv.grid = &pre->grid;
  sv.pos = &pre->pos;
  sv.keys = &pre->keys;
  sv.weak = weak_on_ && intensity_valid_ && pcl::traits::has_intensity_v<PointT>;
  // R8's gate (times rho) and window, |d elevation| <= 1.5 dE and |d azimuth| <= kappa dA, tested
  // as sines of the angle differences (no arcus function per candidate; both are below 90 deg).
  sv.ring_gate = kappa_ * sensor_.elevation_step;
  sv.sin_el = std::sin (std::min (M_PI / 2, 1.5 * sensor_.elevation_step));
  sv.sin_az = std::sin (std::min (M_PI / 2, kappa_ * sensor_.azimuth_step));
  sv.sin_half_az = std::sin (std::min (M_PI / 2, 0.5 * sensor_.azimuth_step));
  // R8's window by elevation: for each entry of the ring-gap table, its gate and its window, the
  // larger of the ring spacing and the entry's gap; an entry holds the elevations nearer to it
  // than to its neighbours, bounded at the sines of the midpoints.
  ring_windows_.clear ();
  ring_bounds_.clear ();
  for (std::size_t k = 0; k < sensor_.ring_gaps.size (); ++k)
  {
    const double de = std::max (sensor_.elevation_step, sensor_.ring_gaps[k].second);
    ring_windows_.emplace_back (kappa_ * de, std::sin (std::min (M_PI / 2, 1.5 * de)));
    if (k > 0)
      ring_bounds_.push_back (std::sin (0.5 * (sensor_.ring_gaps[k - 1].first + sensor_.ring_gaps[k].first)));
  }
  // R9's widest angle from the ray.
  sv.max_phi = std::min (M_PI / 2, gap_steps_ * sensor_.azimuth_step);
  sv.cos_max_phi = std::cos (sv.max_phi);

  const std::uint32_t P = persistenceScans ();
  const std::uint32_t forget = static_cast<std::uint32_t> (std::ceil (tau_forget_ * sensor_.scan_rate));
  // R3: a voxel whose first observation is P scans old and not forgotten.
  auto oldEnough = [&] (const ratf::VoxelMap::Voxel &v) { return v.seen && v.last + forget >= scan_ && scan_ >= v.first + P; };
  const pcl::Indices &todo = *indices_;
  const bool shadow = shadow_support_ && sensor_.rings;
  lone_.clear ();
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
    ratf::VoxelMap::Voxel *const voxel = map_.find (keys[index]);  // no insertion before the map update: stays valid
    const bool known = voxel != nullptr;
    std::uint8_t reason = Unsupported, support = 0;
    if (known && voxel->confirmed && persistence_)
    {
      reason = Persistent;  // R2
      if (free_space && free_space_veto_.says (fsg, pw, 3, true))  // R4: passes >= 3 and no hit
      {
        voxel->confirmed = false;
        reason = Revoked;
      }
    }
    else
    {
      // The range and R(rho), the sampling step that R6, R3 across faces and R10 allow.
      const double rho = (pw - sv.origin).norm (), tol = supportRadius (rho);
      // R4 vetoes what in-scan support keeps: passes >= 2 and passes > hits.
      auto keepInScan = [&] (std::uint8_t r) {
        reason = free_space && free_space_veto_.says (fsg, pw, 2, false) ? static_cast<std::uint8_t> (Vetoed) : r;
      };
      if (confirmation_ && known && oldEnough (*voxel))
        reason = Confirmed;  // R3
      else if ((reach_on_ && rho > reach_) || (support = inScanSupport (sv, index)) == 1)
        // R5 first: beyond the reach the return is kept whatever its support, and far returns
        // have the widest R(rho), the costliest search.
        keepInScan (support == 1 ? Supported : BeyondReach);
      else if (map_support_)
      {
        // R6: a confirmed voxel whose returns lie within r_v of the point (box distance; of the 27
        // voxels around it, those whose cells are that near), on their shape.
        const double D2 = voxel_ * voxel_;
        if (map_.anyNear (pw, voxel_, D2, [&] (const ratf::VoxelMap::Voxel &v) {
              return v.confirmed && ratf::VoxelMap::boxDistance2 (pw, v) <= D2 &&
                     (!map_shape_ || ratf::VoxelMap::onShape (pw, v, shape_sigmas_, tol));
            }))
          reason = Adjacent;
      }
      // R8 and R9 are in-scan support: only with R1 on, vetoed by R4 as R1's support is, and not
      // for a return R7 calls weak (it needs a surface within R(rho), not a beam's neighbour).
      auto bridgeable = [&] {
        return support_ && support != 2 && !(sv.weak && detail::ratfIntensity (p) < weakThreshold (rho));
      };
      // R8 after R6: both keep, and R6 costs 27 lookups where R8 searches kappa rho dE.
      if (reason == Unsupported && ring_support && bridgeable () && acrossRings (sv, index))
        keepInScan (AcrossRings);
      // R3 across voxel faces after R1-R8 but before R9: it costs 27 lookups, and only returns no
      // other rule keeps need it. A pending voxel P scans old, not forgotten, whose returns lie
      // within R(rho) of the point: the sampling step a static return wanders by.
      if (reason == Unsupported && confirmation_)
      {
        const double T2 = tol * tol;
        if (map_.anyNear (pw, voxel_, T2, [&] (const ratf::VoxelMap::Voxel &v) {
              return oldEnough (v) && ratf::VoxelMap::boxDistance2 (pw, v) <= T2;
            }))
          reason = Confirmed;
      }
      if (reason == Unsupported && gap_support_ && bridgeable () && acrossGap (sv, index))
        keepInScan (AcrossGap);
      // R10 last: it searches the lone returns of P scans.
      if (reason == Unsupported && track_support_ && tracks_.onTrack (pw, tol, P, scan_, track_reach_))
        reason = AlongTrack;
      // R11: the place of the sensor frame where a lone return of P or more scans before was,
      // the sensor having moved since; an arc stays where it was born in the world. A return of
      // something mounted with the sensor moves between scans by the firing grid's drift, one
      // step rho dA, not by R(rho).
      if (reason == Unsupported && mount_support_ &&
          mounts_.mounted (sv.to_frame * (pw - sv.origin), pw, std::max (r_min_, rho * sensor_.azimuth_step), P, forget, scan_))
        reason = Mounted;
      // R6 along a wire, last: it searches the most voxels. A wire crosses the rings one return at a
      // time, the next crossing rho dE / sin(a) along it for a wire at angle a to the scan lines,
      // farther than the voxel R6 looks at once the wire is seen at range. A confirmed voxel whose
      // returns lie on a line is extended along it up to 2 kappa rho dE (a >= 30 deg), within half
      // R(rho) across: the return lies on the wire itself, off the line by the beam's own step.
      if (reason == Unsupported && map_support_ && map_shape_ && sensor_.rings)
      {
        const double D = std::max (voxel_, 2.0 * kappa_ * rho * sensor_.elevation_step), across = wireTube (rho);
        if (map_.anyNear (pw, voxel_, D * D, [&] (const ratf::VoxelMap::Voxel &v) {
              return v.confirmed && ratf::VoxelMap::boxDistance2 (pw, v) <= D * D && ratf::VoxelMap::onLine (pw, v, shape_sigmas_, across);
            }, static_cast<std::int64_t> (std::ceil (D / voxel_))))
          reason = Adjacent;
      }
      if (reason == Unsupported && support == 2)
        reason = Weak;  // diagnostics: R1 alone would have kept it
      if (reason == Unsupported && shadow)
        lone_.push_back (index);
    }
    reasons_[index] = reason;
  }

  // R12 after every other decision of the scan: the structure that casts a shadow is what R2 and
  // R3 kept, wherever in the scan it lies. An arc particle floats in free air and is seen against
  // what lies behind it; the rays just beside it across rings go on past it. A return whose
  // neighbouring rays on both sides ended nearer, on structure older than any arc, was seen
  // through an opening of that structure (foliage, a fence, a window) narrower than two ring gaps.
  if (!lone_.empty ())
  {
    shadows_.begin (sensor_.azimuth_step);
    for (const auto index : lone_)
      shadows_.want (sv.to_sensor * ((*input_)[index].getVector3fMap () - sv.origin));
    const Eigen::Matrix3f &M = sv.to_sensor;
    for (const auto index : todo)
      if (index >= 0 && static_cast<std::size_t> (index) < n && (reasons_[index] == Persistent || reasons_[index] == Confirmed))
      {
        const PointT &q = (*input_)[index];
        const float dx = q.x - sv.origin.x (), dy = q.y - sv.origin.y (), dz = q.z - sv.origin.z ();
        shadows_.add (M (0, 0) * dx + M (0, 1) * dy + M (0, 2) * dz, M (1, 0) * dx + M (1, 1) * dy + M (1, 2) * dz,
                      [&] { return M (2, 0) * dx + M (2, 1) * dy + M (2, 2) * dz; });
      }
    shadows_.commit ();
    for (const auto index : lone_)
      if (inShadow (sv, index))
        reasons_[index] = Shadowed;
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
    const PointT &q = (*input_)[index];
    const float c[3] = {q.x, q.y, q.z};
    ratf::VoxelMap::observe (map_.at (keys[index]), c, scan_, forget, r == Confirmed);
  }

  // R10's and R11's stores: this scan's lone returns join; those older than P scans (R10) or
  // tau_forget (R11) leave.
  if (track_support_ || mount_support_)
  {
    if (track_support_)
      tracks_.begin (scan_, P);
    if (mount_support_)
      mounts_.begin (scan_, forget);
    for (const auto index : todo)
    {
      if (index < 0 || static_cast<std::size_t> (index) >= n)
        continue;
      const auto r = reasons_[index];
      if (r == Unsupported || r == Adjacent || r == Weak || r == AcrossRings || r == AcrossGap || r == AlongTrack ||
          r == Mounted || r == Shadowed)
      {
        const Eigen::Vector3f q = (*input_)[index].getVector3fMap ();
        if (track_support_)
          tracks_.add (q.x (), q.y (), q.z (), scan_);
        if (mount_support_)
          mounts_.add (sv.to_frame * (q - sv.origin), q, scan_);
      }
    }
    if (track_support_)
      tracks_.commit ();
    if (mount_support_)
      mounts_.commit ();
  }

  // Output.
  indices.reserve (indices_->size ());
  for (const auto index : *indices_)
  {
    bool keep = false;
    if (index >= 0 && static_cast<std::size_t> (index) < n && reasons_[index] != NonFinite)
      keep = keeps (reasons_[index]) != negative_;
    if (keep)
      indices.push_back (index);
    else if (extract_removed_indices_)
      removed_indices_->push_back (index);
  }

  // Store this scan as a range image for later scans (R4).
  if (free_space && window_ > 0)
  {
    local_.clear ();
    for (auto i : pre->ids)
      local_.push_back (sv.to_sensor * ((*input_)[i].getVector3fMap () - sv.origin));
    free_space_veto_.add (fsg, local_, sv.to_sensor, sv.origin, window_);
  }
  ++scan_;
}

#define ARCFILTER_INSTANTIATE_RangeAwareTemporalFilter(T) template class PCL_EXPORTS arcfilter::RangeAwareTemporalFilter<T>;
