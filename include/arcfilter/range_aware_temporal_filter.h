#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <deque>
#include <memory>
#include <vector>

#include <Eigen/Geometry>
#include <pcl/filters/filter_indices.h>

#include <arcfilter/voxel_grid_index.h>

namespace arcfilter
{
  /** \brief Range-aware temporal filter (RATF): keeps transient arc returns out of the map at
    * full sensor range without removing sparse real structure.
    *
    * Stateful like the paper's TPRF: every filter() call is the next scan, in the world frame,
    * with sensor_origin_ / sensor_orientation_ set to the scan's sensor pose. Decisions use only
    * the current scan, the past scans and the filter's own voxel map (no delay). Rules, each of
    * which can be switched off for ablation:
    *
    *  R1 range-aware support (setSupport). A spinning lidar's returns on a surface are spaced
    *     rho * dA along a ring (dA = azimuth step, rho = range from the sensor), so a fixed radius
    *     is too small far away. A point has in-scan support when at least K other points of the
    *     SAME scan lie within R(rho) = max(R_min, kappa * rho * dA) (DROR's radius, kappa = 3;
    *     K = 1: an arc particle is smaller than the footprint spacing and returns once per scan).
    *     Only the current scan counts: an arc particle lives 1-4 scans at one place, so its own
    *     earlier returns must not support it (they do in TPRF's multi-scan buffer).
    *  R2 persistence (setPersistence). The filter keeps a voxel map at resolution r_v (default
    *     1 m, the map's r_octree). A point in a voxel already confirmed is kept.
    *  R3 confirmation with hysteresis (setConfirmation). A voxel is confirmed when it has been
    *     observed (any return, supported or not) in two scans at least P scans apart, where
    *     P = ceil(tau_persist * f_scan) and tau_persist (default 0.5 s) exceeds the arc lifetime
    *     (paper: mean 0.26 s, 1-4 scans at 10 Hz), i.e. over more than one M = 2 batch. The
    *     observation that confirms is kept. A pending voxel not observed for tau_forget (default
    *     5 s) forgets its first observation, so two unrelated arcs far apart in time do not
    *     confirm it. The two observations may lie in neighbouring voxels when the return is
    *     within R(rho) (R1's radius, the sampling step along a ring) of the returns observed in the
    *     older voxel (their bounding box): a
    *     static return wanders by that much from scan to scan as the sensor moves, and a voxel
    *     face through a wire or an edge split its observations so that neither voxel confirmed
    *     (env 2: 6 of 8 lost real voxels). No arc confirms itself this way either (it lives fewer
    *     than P scans). Measured: env 2 FP 8 -> 6, env 3 3 -> 2 at 50 m; KITTI lost 72 -> 68
    *     voxels but arcs kept 20 -> 24 (particles beside real returns seen P scans before).
    *     Once confirmed, a voxel stays confirmed (hysteresis: confirmation needs two
    *     separated observations, nothing but free-space evidence, R4, revokes it).
    *  R4 free-space evidence (setFreeSpace). Each past scan of the last W (default 10) is kept as
    *     a spherical range image in its own sensor frame (ring = elevation bin of width dE, column
    *     = azimuth bin of width dA; each pixel stores the return's direction and range). A point p
    *     at range rho_j from scan j's sensor falls inside the footprint of that scan's ray when
    *     the angle between them is <= theta_f = divergence / 2 + aperture / rho_j (the beam's own
    *     footprint: the gap between neighbouring beams, dA, is not beam, and counting it made rays
    *     that passed beside far or thin structure "pass through" it); such
    *     a ray that returned from farther than rho_j + tol passed through p ("pass"), one that
    *     returned within tol of rho_j hit it ("hit"); tol = max(R_min, kappa rho dA). Rays whose
    *     nearest pixel is a ring spacing away do not count (no footprint overlap). A supported
    *     point in an unconfirmed voxel is removed when passes >= 2 and passes > hits; a confirmed
    *     voxel whose point sees passes >= 3 and no hit is unconfirmed (and the point removed).
    *     Off by default: measured on every data set here (3 environments x 3 seeds, KITTI with
    *     particles, docs/accuracy.md) it removed real structure (moving objects, edges seen past)
    *     and no arc that the other rules kept, at about 3x the cost of the rest of the filter.
    *     It is the only rule against arc returns clustered tightly enough to support each other,
    *     so it stays available (setFreeSpace, pcd_filter --ratf-with free-space).
    *
    *  R6 map support (setMapSupport). Real structure is continuous at the map's scale; an arc
    *     particle floats in free air (nearest neighbour 3.13 m in the paper). A return that has no
    *     in-scan support but lies within one voxel size r_v of a confirmed voxel's structure
    *     extends known structure and is kept. The distance is to the bounding box of the returns
    *     observed in that voxel, not to the voxel's cell: the cell is bookkeeping, and
    *     measured from it a return up to 1.7 m from a conductor counted as "next to" it (the arcs
    *     the simulated env 2 kept, 5 of 6, were born 0.9-1.7 m beside a conductor whose cell lay
    *     within 1 m). Only confirmed voxels count, so an arc's own earlier returns never support
    *     it. This is what keeps the single
    *     hits on conductors, lattice members and the edges of the sensor's field of view, which
    *     a spinning lidar samples once per pass: measured on the simulated flights it cut the
    *     real voxels lost by 3-5x (docs/accuracy.md).
    *     Shape test (setMapSupportShape): arcs are born at the energized conductor, so the arc
    *     returns R6 kept were beside a wire, 0.5-1 m across it, where no return of the wire can
    *     lie. The return must also lie on the structure's shape: along the two thinnest
    *     principal axes of the voxel's returns (across a wire; the normal and, loosely, the
    *     in-plane width of a surface), within C sigma + R(rho) of their mean, sigma the returns'
    *     spread along that axis (the structure's thickness and the range noise) and R(rho) the
    *     sampling step a return wanders by between scans. The longest axis is free: a wire or an
    *     edge goes on past what was seen. C = 5 (default) is a 5-sigma bound, which a return of
    *     the same structure with Gaussian range noise exceeds once in 10^6; voxels with fewer
    *     than 4 returns (always coplanar) have no measured shape and keep the box test alone.
    *     Measured (docs/accuracy.md): the simulated flights score the same for every C from 3
    *     to 10 (the arcs lie tens of sigma off a wire), KITTI's real voxels lost fall from 47 to
    *     41 over that range (34 without the test).
    *
    *  R5 arc reach (setArcReach). Arc particles are produced by the field around the energized
    *     conductor the drone works on: the paper measured them up to 39.71 m from the contact
    *     point (Sec. III-B). An unsupported return farther than D_reach (default 40 m) from the
    *     sensor cannot be an arc particle and is kept (free-space evidence, R4, still removes
    *     it); at long range, where real structure is sparsest, nothing real is removed. R5 is
    *     decided before R1's search, so such a return's reason is BeyondReach even when R1
    *     would support it.
    *
    *  R7 weak returns (setWeakReturns). A small airborne particle (snowflake, droplet, dust, arc
    *     debris) fills only part of the beam footprint, so its return is weak compared with a
    *     surface at the same range: a surface fills the footprint and its range-compensated
    *     reflectivity does not depend on range, while a particle's falls with the footprint's area.
    *     A return weaker than I_weak therefore needs the support of a surface instead of R1's K:
    *     at least as many other points within R(rho) as the last return of a scan line has along
    *     its ring, K_w(rho) = max(K_w, floor(R(rho) / (rho dA))) (K_w default 3). That is kappa = 3
    *     where R = kappa rho dA, and more near the sensor, where the R_min floor holds more of the
    *     ring (5 at 5 m for a VLP-16); a particle next to one or two others has 1 or 2. A weak
    *     return with K neighbours of which one is not weak is kept as R1 keeps it: a beam that
    *     straddles a surface's edge (mixed pixel) or grazes it also fills only part of its
    *     footprint, but it lies beside the surface's full returns, while a particle in free air
    *     has only other particles (weak too) around it.
    *     I_weak is in the sensor's intensity units. The default, 1, is one step of an 8-bit
    *     reflectivity scale on which a white diffuse surface reads 100 (Velodyne calibrated
    *     reflectivity): darker than any natural surface seen face-on. For a sensor that reports
    *     raw, not range-compensated, intensity, a reference range R_ref gives LIOR's range form
    *     I_weak (R_ref / rho)^2 (a surface's raw intensity falls as 1 / rho^2, see lior.h).
    *     R7 only raises the support a return needs: a weak return that lacks it is treated as
    *     unsupported, so R2, R3, R5 and R6 still keep it (weak returns on confirmed structure
    *     stay in multi-scan runs) and R4 is unchanged. Arc returns have no predictable intensity,
    *     so R7 only removes more and no arc is kept out by R7 alone by design. It acts only on
    *     point types with an `intensity` field and only while setIntensityValid(true) (a cloud
    *     read from a file without intensity reads 0 everywhere).
    *
    *  R8 support across rings (setRingSupport). A spinning lidar samples a surface on a grid of
    *     two steps: rho dA along a ring, which R1's radius covers, and rho dE across rings (dE the
    *     ring spacing: 2 deg on a VLP-16, 10 dA; 0.4 deg on an HDL-64E). A return whose ring has no
    *     other return near it (the end of a scan line at an edge, structure thinner than dA such
    *     as a pole, branch, wire or lattice member, foliage, a surface seen at grazing incidence,
    *     a dark patch with dropouts) still has its neighbours on the adjacent rings, and R1 alone
    *     removed it. On KITTI with injected particles (kitti00, 20 frames) every real voxel ratf
    *     lost without R8 held only returns that R1 left unsupported, mostly 20-40 m from the
    *     sensor. Their nearest other return was a median 0.25 m away and most often on the
    *     adjacent ring; an arc particle's is about 3 m away (paper: 3.13 m). A return that R1
    *     leaves unsupported (and that R7 does not call weak) and that R6 does not keep is kept
    *     (R4, when on, vetoes it as it vetoes R1's support) when K other returns of the same scan lie in the
    *     window of its neighbouring beams: elevation within 1.5 dE of its own (the adjacent ring
    *     on either side, with half a spacing for rings that are unevenly spaced, as on an
    *     HDL-64E), azimuth within kappa dA (R1's own window along the ring, which also covers the
    *     lasers' staggered firing azimuths), and within kappa rho dE in 3D: the spacing of
    *     adjacent rings on a surface seen at incidence up to acos(1 / kappa) = 70.5 deg, R1's
    *     bound along the ring applied across it. The window is a thin column, not a sphere: an
    *     isolated particle's neighbour would have to lie exactly on the beam next to it. Only
    *     the current scan counts, as for R1. Measured (docs/accuracy.md): KITTI real voxels lost
    *     2.64 -> 0.95 %; F1 up on every simulated flight (3 environments x 3 seeds, 50 m and full
    *     range) with no arc voxel more kept; WADS point F1 89.5 -> 93.9. A sphere of radius
    *     kappa rho dE, or a window two rings high, saved more real voxels on KITTI but kept arcs
    *     on the VLP-16 flights, whose 2 deg rings are far apart.
    *
    *  R9 support across dropouts (setGapSupport). A ring misses returns where too little light
    *     comes back: dark, wet or specular patches, and far surfaces near the detection limit,
    *     return nothing for some firings. A return on such a surface has its nearest neighbours
    *     a few steps away, beyond R1's kappa steps, although they lie on the same surface. A
    *     return that R1, R6 and R8 leave unsupported (and that R7 does not call weak) is kept (R4,
    *     when on, vetoes it as it vetoes R1's support) when K other returns of the same scan lie
    *     within the angle G dA of its ray (any direction, G the longest dropout bridged) and
    *     within kappa rho phi of it in 3D, phi the angle actually spanned: the surface between
    *     them seen at incidence up to 70.5 deg, R1's bound over a longer step. An arc particle
    *     floats in free air, so the returns nearest to it in angle lie much farther from it in
    *     3D, or many steps away. G = 8 (default) comes from real data: on the KITTI frames
    *     (HDL-64E) 1340 of the 1565 real returns that R1 and R8 left unsupported have such a
    *     neighbour within 8 steps (median 4.1 steps), and 9 of 942 injected particle returns do
    *     (median 60); on the simulated VLP-16 flights no arc return has one within 10 steps, and
    *     every G from 5 to 8 gives the same scores there (docs/accuracy.md).
    *
    *  R10 support along a track (setTrackSupport). The sensor moves, so each ring sweeps across
    *     thin static structure (a wire, a lattice member, an edge seen at range) and the place
    *     where it crosses it moves smoothly from scan to scan: such structure's lone returns lie on
    *     a track, and at a steady sensor velocity the return of scan s lies where two earlier ones
    *     point, p_b + (p_b - p_a) (s - b) / (b - a), a < b < s. A return that no other rule keeps
    *     is kept when two lone returns (returns R1, R2, R3 and R5 did not keep) of two of the last P
    *     scans (R3's persistence span), within L of it, predict it within R(rho), and they moved
    *     faster than 2 R(rho) per scan. An arc particle stays where it was born, its returns
    *     wandering by R(rho) each, so it makes no such track; the pace bound also leaves out a
    *     particle that drifts slowly (the simulated arcs rise about 0.13 m per scan). L = 6 m
    *     (default) bounds the search; measured on the removed lone returns of the simulated
    *     flights, L = 1.5, 3 and 6 m save 27, 100 and 135 of 410 real ones and no arc, and on KITTI
    *     12, 26 and 43 of 230 real ones and 2 of 939 particle returns, before the pace bound
    *     (docs/accuracy.md). Where more than 128 lone returns of those scans lie within L of a
    *     return (snow, spray, foliage, or R1 switched off), R10 keeps nothing: tracks form there
    *     by chance, and the pairs cost their count squared (a 10-frame WADS sequence took twice
    *     as long with a bound of 512).
    *
    * A point that is not kept by R1 (with R7's demand, and not vetoed by R4), R2, R3, R5, R6, R8, R9 or R10 is removed. Points with a
    * NaN/Inf coordinate are never kept. Decisions are deterministic (no randomness).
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
      };

      explicit RangeAwareTemporalFilter (bool extract_removed_indices = false)
        : pcl::FilterIndices<PointT> (extract_removed_indices)
      {
        filter_name_ = "RangeAwareTemporalFilter";
      }

      /** \brief Sensor geometry. */
      void setSensor (const Sensor &s) { sensor_ = s; }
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
      /** \brief Number of confirmed voxels. */
      std::size_t confirmedVoxels () const;

      /** \brief Why the last call kept or removed each point (diagnostics, tests). */
      enum Reason : std::uint8_t { NonFinite = 0, Supported, Persistent, Confirmed, Vetoed, Revoked, Unsupported, BeyondReach, Adjacent, Weak,
                                   AcrossRings, AcrossGap, AlongTrack };
      const std::vector<std::uint8_t> &getLastReasons () const { return reasons_; }
      /** \brief Whether a point with this reason is kept. */
      static bool keeps (std::uint8_t r)
      {
        return r == Supported || r == Persistent || r == Confirmed || r == BeyondReach || r == Adjacent || r == AcrossRings ||
               r == AcrossGap || r == AlongTrack;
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
      struct Voxel
      {
        std::uint32_t first = 0, last = 0;
        bool seen = false;        // first/last are valid
        bool confirmed = false;
        // Bounding box of the returns observed in the voxel since `first` (R3 across faces and R6
        // measure from it, not from the cell); valid while seen.
        float lo[3] = {0.f, 0.f, 0.f}, hi[3] = {0.f, 0.f, 0.f};
        // Count, mean and scatter (xx, xy, xz, yy, yz, zz) of the same returns, for R6's shape
        // test. Welford's update: E[xx] - m m^T in float loses a conductor's millimetre spread
        // to cancellation over thousands of returns.
        std::uint32_t n = 0;
        float mean[3] = {0.f, 0.f, 0.f}, m2[6] = {0.f, 0.f, 0.f, 0.f, 0.f, 0.f};
      };
      struct Pixel
      {
        float x, y, z;  // the return's direction (unit)
        float r;        // its range; 0: no return
      };
      struct RangeImage
      {
        Eigen::Matrix3f to_sensor;   // world -> sensor rotation
        Eigen::Vector3f origin;
        int rings = 0, cols = 0;
        std::vector<double> ring_bounds;  // sin of the elevations between rings -2 .. rings + 1
        std::vector<Pixel> pixels;   // the rows of the rings that hold a return
        std::vector<std::size_t> row_start;  // per ring: its row in pixels (rings with a return)
        std::vector<float> ring_z;   // per ring: lowest and highest z of its rays' directions
      };
      int ringOf (const Eigen::Vector3f &d, const RangeImage &im) const;
      int columnOf (const Eigen::Vector3f &d, const RangeImage &im) const;
      /** One past scan's vote on world point pw: 0 none, 1 pass, 2 hit. */
      int freeSpaceVote (const RangeImage &im, const Eigen::Vector3f &pw) const;
      /** passes >= min_passes and (no hit, or passes > hits), stopping once settled. */
      bool freeSpaceSays (const Eigen::Vector3f &pw, int min_passes, bool any_hit_clears) const;
      void buildImage (const std::vector<Eigen::Vector3f> &pts, RangeImage &im);
      std::array<std::int64_t, 3> voxelOf (const Eigen::Vector3f &p) const;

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
      double reach_ = 40.0;
      bool weak_on_ = true, intensity_valid_ = true;
      float weak_intensity_ = 1.f;
      int weak_k_ = 3;
      double weak_reference_range_ = 0.0;

      std::uint32_t scan_ = 0;
      // The confirmation map: open addressing, linear probing. std::unordered_map's node per
      // voxel and prime modulo per lookup were a fifth of the filter's time.
      struct VoxelSlot
      {
        std::uint64_t key;
        Voxel v;
      };
      static constexpr std::uint64_t kNoVoxel = ~std::uint64_t (0);  // ratfPack uses 63 bits
      Voxel *findVoxel (std::uint64_t key);
      Voxel &voxelAt (std::uint64_t key);  // inserts a fresh voxel if absent
      /** Fetch the slot of the point a few places after todo[j] into the cache. */
      void prefetchVoxelAhead (const pcl::Indices &todo, const std::vector<std::uint64_t> &keys, std::size_t j) const;
      std::vector<VoxelSlot> voxel_slots_;
      std::size_t voxel_count_ = 0;
      std::deque<RangeImage> images_;
      std::vector<std::uint8_t> reasons_;
      // R10: the lone returns (not kept by R1, R2, R3 or R5) of the last P scans, sorted by x.
      struct TrackPoint
      {
        float x, y, z;
        std::uint32_t scan;
      };
      std::vector<TrackPoint> track_, track_scratch_;
      std::vector<const TrackPoint *> track_near_;  // onTrack's candidates (keeps its allocation)
      static constexpr std::size_t kTrackMaxNear = 128;
      bool onTrack (const Eigen::Vector3f &q, double tol, std::uint32_t window);
      double supportCell () const
      {
        const double ring_cell = ring_support_ ? kappa_ * sensor_.elevation_step * reach_ : 0.0;
        return std::max ({r_min_, supportRadius (reach_), ring_cell, 1e-3});
      }
      Prepared own_;  // when no prepared scan was given (keeps its allocations)
      std::shared_ptr<const Prepared> prepared_;
      std::vector<Eigen::Vector3f> local_;  // the scan in its sensor frame, for its range image
      std::vector<int> ring_scratch_;
  };
}

#if defined(ARCFILTER_NO_PRECOMPILE) || defined(PCL_NO_PRECOMPILE)
#include <arcfilter/impl/range_aware_temporal_filter.hpp>
#endif
