#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include <Eigen/Geometry>
#include <pcl/filters/filter_indices.h>

#include <arcfilter/filters/ratf/disc_plane.h>
#include <arcfilter/filters/ratf/free_space.h>
#include <arcfilter/filters/ratf/mount_store.h>
#include <arcfilter/filters/ratf/shadow_index.h>
#include <arcfilter/filters/ratf/track_store.h>
#include <arcfilter/filters/ratf/voxel_map.h>
#include <arcfilter/filters/voxel_grid_index.h>

namespace arcfilter
{
  /** \brief Range-aware temporal filter (ratf): keeps transient arc returns out of the map at
    * full sensor range without removing sparse real structure.
    *
    * Stateful like the paper's TPRF: every filter() call is the next scan, in the world frame,
    * with sensor_origin_ / sensor_orientation_ set to the scan's sensor pose. Decisions use only
    * the current scan, the past scans and the filter's own voxel map (no delay). A return is kept
    * by the first rule that vouches for it; each rule can be switched off:
    *
    *  R1 in-scan support (setSupport): K other returns of the same scan within
    *     R(rho) = max(R_min, kappa rho dA), the spacing of a spinning sensor's returns along a ring
    *     at range rho. Only the current scan counts: an arc particle stays put for its 1-4 scans,
    *     so its own earlier returns must not support it.
    *  R2 persistence (setPersistence): a return in a confirmed voxel of the map is kept.
    *  R3 confirmation (setConfirmation): a voxel observed in two scans P = ceil(tau_persist
    *     f_scan) apart is confirmed (tau_persist exceeds the arc lifetime), also across a voxel
    *     face when the return lies within R(rho) of the older voxel's returns; an unconfirmed
    *     voxel forgets after tau_forget.
    *  R4 free-space veto (setFreeSpace, off by default): see ratf::FreeSpaceVeto.
    *  R5 arc reach (setArcReach): returns farther than D_reach from the sensor are kept; arcs are
    *     born at the conductor the drone inspects.
    *  R6 map support (setMapSupport, setMapSupportShape): a lone return within one voxel size of
    *     a confirmed voxel's returns, and on their shape (within C sigma + R(rho) across the two
    *     thinnest principal axes), extends known structure. With rings and the shape test, a
    *     voxel whose returns lie on a line (a wire) is extended along it up to 2 kappa rho dE,
    *     within C sigma + R(rho) / 2 across: the wire's next crossing by the rings.
    *  R7 weak returns (setWeakReturns): a return weaker than I_weak(rho) needs K_w(rho) neighbours
    *     within R(rho), or one that is not weak: a partial footprint on an edge is weak and has a
    *     full-strength surface beside it.
    *  R8 support across rings (setRingSupport): a neighbour in the adjacent rings of the same
    *     azimuth column within kappa rho dE (thin structure crossing the scan lines), or returns
    *     of the next two rings on one line with the point, evenly spaced (a wire crossing the
    *     scan lines at a shallow angle).
    *  R9 support across gaps (setGapSupport): a return within G azimuth steps of the ray's
    *     direction and within kappa rho phi of the point, phi the angle between them (a dropout
    *     between two returns of one structure); without rings (Sensor::rings), a return behind
    *     the point must lie within rho phi of its range (a surface facing the sensor). A wire's
    *     return supports only a point on its line.
    *  R10 support along a track (setTrackSupport): see ratf::TrackStore.
    *  R11 support in the sensor frame (setMountSupport): see ratf::MountStore.
    *  R12 support in a shadow (setShadowSupport): with rings, a return whose neighbouring rays,
    *     the firings of the rings above and below at its azimuth, ended nearer on confirmed
    *     structure: it was seen through an opening of that structure, not in the free air
    *     where arc particles float.
    *
    * docs/filters.md gives the physical reason for each rule and its measured effect. Points with
    * a NaN/Inf coordinate are never kept. Decisions are deterministic.
    */
  template <typename PointT>
  class RangeAwareTemporalFilter : public pcl::FilterIndices<PointT>
  {
    protected:
      using PointCloud = typename pcl::FilterIndices<PointT>::PointCloud;

    public:
      using Ptr = std::shared_ptr<RangeAwareTemporalFilter<PointT> >;
      using ConstPtr = std::shared_ptr<const RangeAwareTemporalFilter<PointT> >;

      /** \brief Sensor geometry (defaults: Velodyne VLP-16 at 10 Hz). */
      struct Sensor
      {
        double azimuth_step = 0.2 * M_PI / 180.0;     ///< dA, rad
        double elevation_step = 2.0 * M_PI / 180.0;   ///< dE, rad (ring spacing)
        double divergence = 3.0e-3;                   ///< full beam divergence, rad
        double aperture = 0.005;                      ///< footprint radius at the sensor, m
        double scan_rate = 10.0;                      ///< f_scan, Hz
        /// The spin axis in the sensor frame (R8's rings and R4's image are about it).
        Eigen::Vector3d spin_axis = Eigen::Vector3d::UnitZ ();
        /// Whether the returns lie on rings (a spinning sensor). false for a pattern without them
        /// (a rosette): R4 and R8 do not act, azimuth_step is the spacing between neighbouring
        /// returns, and R9 takes its ring-free form.
        bool rings = true;
        /// R8's ring gap by elevation about the spin axis: (elevation, dE) pairs in rad, ascending;
        /// a return takes the dE of the entry nearest its elevation. Empty: elevation_step.
        std::vector<std::pair<double, double> > ring_gaps;
      };

      explicit RangeAwareTemporalFilter (bool extract_removed_indices = false)
        : pcl::FilterIndices<PointT> (extract_removed_indices)
      {
        filter_name_ = "RangeAwareTemporalFilter";
      }

      /** \brief Sensor geometry. Between scans it keeps what the filter has learnt, except R4's
        * range images, which are of the old sampling. */
      void setSensor (const Sensor &s)
      {
        sensor_ = s;
        free_space_veto_.clear ();
      }
      const Sensor &getSensor () const { return sensor_; }

      /** \brief R1: radius multiplier kappa (default 3), R_min in m (default 0.1), K (default 1). */
      void setSupport (bool on, double kappa = 3.0, double r_min = 0.1, int k = 1)
      { support_ = on; kappa_ = kappa; r_min_ = r_min; k_ = k; }
      /** \brief R1 radius at range rho. */
      double supportRadius (double rho) const { return std::max (r_min_, kappa_ * rho * sensor_.azimuth_step); }

      /** \brief R2 on/off (default on). */
      void setPersistence (bool on) { persistence_ = on; }
      /** \brief R3 on/off, tau_persist and tau_forget in s (defaults on, 0.5, 5). */
      void setConfirmation (bool on, double tau_persist = 0.5, double tau_forget = 5.0)
      { confirmation_ = on; tau_persist_ = tau_persist; tau_forget_ = tau_forget; }
      /** \brief R4 on/off and the number W of past scans kept as range images (defaults off, 10). */
      void setFreeSpace (bool on, std::size_t window = 10) { free_space_ = on; window_ = window; }
      /** \brief R5 on/off and D_reach in m (defaults on, 40). */
      void setArcReach (bool on, double reach = 40.0) { reach_on_ = on; reach_ = reach; }
      bool getArcReach () const { return reach_on_; }
      /** \brief R6 on/off (default on). */
      void setMapSupport (bool on) { map_support_ = on; }
      bool getMapSupport () const { return map_support_; }
      /** \brief R6's shape test on/off and its bound C in standard deviations (defaults on, 5). */
      void setMapSupportShape (bool on, double sigmas = 5.0) { map_shape_ = on; shape_sigmas_ = sigmas; }
      bool getMapSupportShape () const { return map_shape_; }
      /** \brief R8 on/off (default on; acts only with R1 on). */
      void setRingSupport (bool on) { ring_support_ = on; }
      bool getRingSupport () const { return ring_support_; }
      /** \brief R9 on/off and G, the longest dropout bridged in azimuth steps (defaults on, 8;
        * acts only with R1 on). */
      void setGapSupport (bool on, double steps = 8.0) { gap_support_ = on; gap_steps_ = steps; }
      bool getGapSupport () const { return gap_support_; }
      /** \brief R10 on/off and L, how far (m) from a return the earlier returns of its track are
        * looked for (defaults on, 6). */
      void setTrackSupport (bool on, double reach = 6.0) { track_support_ = on; track_reach_ = reach; }
      bool getTrackSupport () const { return track_support_; }
      /** \brief R11 on/off (default on): a lone return at the place of the sensor frame where an
        * earlier scan had one, P scans or more before and within tau_forget, after the sensor moved. */
      void setMountSupport (bool on) { mount_support_ = on; }
      bool getMountSupport () const { return mount_support_; }
      /** \brief R12 on/off (default on; acts only with rings): a return in the shadow of confirmed
        * structure, which the firings of the rings above and below at its azimuth hit nearer. */
      void setShadowSupport (bool on) { shadow_support_ = on; }
      bool getShadowSupport () const { return shadow_support_; }
      /** \brief R7 on/off, I_weak in intensity units, the least K_w and R_ref in m (defaults on, 1, 3, 0;
        * R_ref = 0: the intensity is range-compensated and I_weak holds at every range).
        */
      void setWeakReturns (bool on, float intensity = 1.f, int k = 3, double reference_range = 0.0)
      { weak_on_ = on; weak_intensity_ = intensity; weak_k_ = k; weak_reference_range_ = reference_range; }
      bool getWeakReturns () const { return weak_on_; }
      /** \brief R7 threshold at range rho: returns below it are weak. */
      double weakThreshold (double rho) const;
      /** \brief R7 support K_w(rho) a weak return at range rho needs (other points within R(rho)). */
      int weakSupport (double rho) const;
      /** \brief Whether the input's intensity field holds measurements (default true). Clouds read
        * from files without one carry intensity 0; set false for them and R7 does not act.
        */
      void setIntensityValid (bool valid) { intensity_valid_ = valid; }
      bool getIntensityValid () const { return intensity_valid_; }
      /** \brief Voxel size of the confirmation map, m (default 1). */
      void setVoxelSize (double v) { voxel_ = v; }

      bool getSupport () const { return support_; }
      bool getPersistence () const { return persistence_; }
      bool getConfirmation () const { return confirmation_; }
      bool getFreeSpace () const { return free_space_; }
      double getVoxelSize () const { return voxel_; }
      /** \brief P, the persistence span in scans. */
      std::uint32_t persistenceScans () const;

      /** \brief Forget all scans and the voxel map. */
      void reset ();

      /** \brief With \a on false, each scan is judged on its own: what earlier scans left (R2-R4,
        * R6, R10, R11) is cleared before each one, exactly as a new filter would judge it. For frames
        * whose poses do not register them (identity poses on a moving vehicle), where the memory
        * of one frame would support noise at the same place in the next. On by default. */
      void setTemporalMemory (bool on) { temporal_ = on; }
      bool getTemporalMemory () const { return temporal_; }
      /** \brief Number of confirmed voxels. */
      std::size_t confirmedVoxels () const;

      /** \brief Why the last call kept or removed each point (diagnostics, tests). */
      enum Reason : std::uint8_t { NonFinite = 0, Supported, Persistent, Confirmed, Vetoed, Revoked, Unsupported, BeyondReach, Adjacent, Weak,
                                   AcrossRings, AcrossGap, AlongTrack, Mounted, Shadowed };
      const std::vector<std::uint8_t> &getLastReasons () const { return reasons_; }
      /** \brief Whether a point with this reason is kept. */
      static bool keeps (std::uint8_t r)
      {
        return r == Supported || r == Persistent || r == Confirmed || r == BeyondReach || r == Adjacent || r == AcrossRings ||
               r == AcrossGap || r == AlongTrack || r == Mounted || r == Shadowed;
      }

      /** \brief R4 counts for world point \a p against the stored past scans. */
      void freeSpaceVotes (const Eigen::Vector3f &p, int &passes, int &hits) const;

      /** \brief What filter() derives from a scan alone, before it looks at any earlier scan: the
        * finite points, R1's neighbour grid over them and each point's voxel (half the filter's
        * time on a VLP-16 scan). prepare() makes it, on any thread, so that a pipeline can build
        * it for the next scan while filter() judges this one.
        */
      struct Prepared
      {
        const PointCloud *cloud = nullptr;  ///< the cloud it was made for
        std::size_t size = 0;               ///< that cloud's size then
        double cell = 0.0, voxel = 0.0;     ///< the grid cell and voxel size it was made with
        bool support = false;               ///< whether it holds R1's grid
        std::vector<std::uint32_t> ids;     ///< the finite points
        VoxelGridIndex grid;                ///< R1's grid over them
        std::vector<std::uint32_t> pos;     ///< per point: its place in grid
        std::vector<std::uint64_t> keys;    ///< per finite point: its voxel's key
      };
      /** \brief Fill \a out for \a cloud. It reads only the filter's settings, so it may run on
        * another thread while filter() runs, as long as no setter is called meanwhile. \a out
        * keeps its memory from one scan to the next.
        */
      void prepare (const PointCloud &cloud, Prepared &out) const;
      /** \brief The next filter() uses \a p if it was prepared for that call's input with the
        * current settings, and prepares its own otherwise. It lets go of \a p when it returns.
        */
      void setPrepared (std::shared_ptr<const Prepared> p) { prepared_ = std::move (p); }

    protected:
      using pcl::PCLBase<PointT>::input_;
      using pcl::PCLBase<PointT>::indices_;
      using pcl::Filter<PointT>::filter_name_;
      using pcl::Filter<PointT>::getClassName;
      using pcl::Filter<PointT>::removed_indices_;
      using pcl::Filter<PointT>::extract_removed_indices_;
      using pcl::FilterIndices<PointT>::negative_;

      void applyFilter (pcl::Indices &indices) override;

    private:
      // What the in-scan rules (R1, R7, R8, R9) read of the scan being judged.
      struct ScanView
      {
        Eigen::Vector3f origin;
        Eigen::Matrix3f to_sensor;
        Eigen::Matrix3f to_frame;  // world to the sensor's own frame (R11)
        const VoxelGridIndex *grid;
        const std::vector<std::uint32_t> *pos;
        const std::vector<std::uint64_t> *keys;  // each point's voxel
        bool weak;  // R7 acts (on, with a valid intensity field)
        double ring_gate, sin_el, sin_az, sin_half_az;  // R8's gate (times rho), window and own-ring bound
        double max_phi, cos_max_phi;       // R9's widest angle from the ray
      };
      /** R1 with R7's demand: 1 supported, 2 supported only by R1's K (R7 asked for more), 0 not. */
      std::uint8_t inScanSupport (const ScanView &v, pcl::index_t index) const;
      /** R8: a neighbour in the adjacent rings of the same azimuth column, or a wire's crossings of
          the next rings on the point's line. */
      bool acrossRings (const ScanView &v, pcl::index_t index) const;
      /** A return of an adjacent ring: spin frame, grid slot, and whether it lies above the point. */
      struct WireCrossing
      {
        Eigen::Vector3d v;
        std::uint32_t j;
        bool above;
      };
      struct WireCrossings
      {
        std::array<WireCrossing, 8> at;
        std::size_t n = 0;
      };
      /** \a p in the spin frame, relative to the sensor. */
      static Eigen::Vector3d spinFrame (const ScanView &sv, const Eigen::Vector3f &p)
      {
        return (sv.to_sensor * (p - sv.origin)).template cast<double> ();
      }
      /** sin(el_v - el_u) |u| |v| for spin-frame vectors with horizontal norms hu, hv: positive
          when v lies above u. */
      static double elevationSine (const Eigen::Vector3d &u, double hu, const Eigen::Vector3d &v, double hv)
      {
        return v.z () * hu - hv * u.z ();
      }
      /** Whether b lies between a and c as a wire's crossings of three successive rings do: within
          \a tube of the line a-c, a third to two thirds of the way along it, and each spacing at
          least \a gap. */
      static bool wireTriple (const Eigen::Vector3d &a, const Eigen::Vector3d &b, const Eigen::Vector3d &c, double tube,
                              double gap);
      /** Whether \a b lies between a crossing of the ring above and one of the ring below in \a side
          (wireTriple); \a below and \a above, when given, receive them. */
      static bool between (const WireCrossings &side, const Eigen::Vector3d &b, double tube, double gap,
                           Eigen::Vector3d *below = nullptr, Eigen::Vector3d *above = nullptr);
      /** R8 along a wire: the point \a u (spin frame, range rho) and returns of the next two rings
          lie on one line, evenly spaced. */
      bool alongWire (const ScanView &sv, const Eigen::Vector3d &u, double rho, const WireCrossings &side) const;
      /** Whether the return at grid slot \a slot (spin frame \a q) is a wire's crossing of its ring:
          at most one other return of its ring within R(rho), and the crossings \a a and \a c of the
          rings below and above on one line through it (wireTriple). */
      bool wireCrossing (const ScanView &sv, std::uint32_t slot, const Eigen::Vector3d &q, Eigen::Vector3d &a,
                         Eigen::Vector3d &c) const;
      /** R8's window at the elevation of \a u (spin frame): its gate (times rho) and the sine of
          its half-height. */
      std::pair<double, double> ringWindow (const ScanView &sv, const Eigen::Vector3d &u) const;
      /** Whether \a v lies on \a u's side of the spin axis within azimuth \a sin_az (its sine) of
          u (spin frame; h the horizontal norms). */
      static bool inColumn (const Eigen::Vector3d &u, double hu, const Eigen::Vector3d &v, double hv, double sin_az)
      {
        return u.x () * v.x () + u.y () * v.y () > 0.0 && std::fabs (u.x () * v.y () - u.y () * v.x ()) <= sin_az * hu * hv;
      }
      /** Whether \a v lies within the elevation window \a sin_el of \a u and, by \a sin_min or
          more, off u's elevation (spin frame; h the horizontal norms, nu the norm of u). */
      static bool inRingWindow (const Eigen::Vector3d &u, double hu, double nu, const Eigen::Vector3d &v, double hv,
                                double sin_el, double sin_min = 0.0);
      /** R9: a neighbour within G azimuth steps of the ray, within R1's bound or, with rings, in R8's
          window seen edge-on; none from a wire for a point off it. */
      bool acrossGap (const ScanView &v, pcl::index_t index) const;
      /** R12: the firings of the rings above and below at the return's azimuth ended in \a shadows_
          (confirmed structure), nearer by more than 2 R(rho). */
      bool inShadow (const ScanView &sv, pcl::index_t index) const;
      ratf::FreeSpaceVeto::Geometry freeSpaceGeometry () const;
      /** Fetch the voxel of the point a few places after todo[j] into the cache. */
      void prefetchVoxelAhead (const pcl::Indices &todo, const std::vector<std::uint64_t> &keys, std::size_t j) const;
      /** How far off a wire's line a return of the wire may lie at range rho (R6 along a wire, R9's
          wire test): half R(rho), the beam's own lateral step, and at least R_min. */
      double wireTube (double rho) const { return std::max (r_min_, 0.5 * supportRadius (rho)); }
      double supportCell () const
      {
        const double ring_cell = ring_support_ && sensor_.rings ? kappa_ * sensor_.elevation_step * reach_ : 0.0;
        return std::max ({r_min_, supportRadius (reach_), ring_cell, 1e-3});
      }

      Sensor sensor_;
      bool support_ = true, persistence_ = true, confirmation_ = true, free_space_ = false;
      double kappa_ = 3.0, r_min_ = 0.1;
      int k_ = 1;
      double tau_persist_ = 0.5, tau_forget_ = 5.0;
      std::size_t window_ = 10;
      double voxel_ = 1.0;
      bool reach_on_ = true;
      bool map_support_ = true;
      bool map_shape_ = true;
      double shape_sigmas_ = 5.0;
      bool ring_support_ = true;
      bool gap_support_ = true;
      double gap_steps_ = 8.0;
      bool track_support_ = true;
      double track_reach_ = 6.0;
      bool mount_support_ = true;
      bool shadow_support_ = true;
      double reach_ = 40.0;
      bool weak_on_ = true, intensity_valid_ = true;
      float weak_intensity_ = 1.f;
      int weak_k_ = 3;
      double weak_reference_range_ = 0.0;

      bool temporal_ = true;
      std::uint32_t scan_ = 0;
      ratf::VoxelMap map_;              // R2, R3, R6
      ratf::FreeSpaceVeto free_space_veto_;  // R4
      ratf::TrackStore tracks_;         // R10
      ratf::MountStore mounts_;         // R11
      ratf::ShadowIndex shadows_;       // R12, of the scan being judged
      std::vector<pcl::index_t> lone_;  // R12's candidates: the returns no other rule keeps
      std::vector<std::uint8_t> reasons_;
      Prepared own_;  // when no prepared scan was given (keeps its allocations)
      std::shared_ptr<const Prepared> prepared_;
      std::vector<Eigen::Vector3f> local_;  // the scan in its sensor frame, for R4's range image
      // R8's window by elevation (from Sensor::ring_gaps): per entry its gate (times rho) and the
      // sine of its elevation window, and the sines of the elevations between entries.
      std::vector<std::pair<double, double> > ring_windows_;
      std::vector<double> ring_bounds_;
  };
}

#if defined(ARCFILTER_NO_PRECOMPILE) || defined(PCL_NO_PRECOMPILE)
#include <arcfilter/filters/impl/range_aware_temporal_filter.hpp>
#endif
