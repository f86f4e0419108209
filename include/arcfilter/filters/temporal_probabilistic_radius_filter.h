#pragma once

#include <cstdint>
#include <vector>

#include <pcl/filters/filter_indices.h>
#include <pcl/search/search.h>

#include <arcfilter/filters/scan_buffer.h>
#include <arcfilter/filters/voxel_grid_index.h>

namespace arcfilter
{
  /** \brief The paper's temporal probabilistic radius filter (TPRF, Sec. IV-A).
    *
    * Stateful: every filter() call is the next scan of a sequence, already in the world frame.
    * Its finite points enter a transient buffer of the last M scans (the newest included), and
    * each point named by setIndices() is judged against all other buffered points:
    *
    *   d_K^2  = squared distance (float, x then y then z) to the K-th nearest other buffered point,
    *            +inf when fewer than K exist; the point's own returns in earlier scans count;
    *   p_keep = max(p_floor, 1 / (1 + exp(-(r^2 - d_K^2) / beta^2)))            (Eq. 2)
    *   kept  <=> h(s, i) <= p_keep                                              (Eq. 3)
    *
    * where s is the scan's sequence number (0 for the first filter() call after construction or
    * reset()) and i the point's index in its input cloud; h is hash() below. Decisions are
    * therefore reproducible bit for bit. With beta = 0 the sigmoid is the step r^2 > d_K^2.
    * Points with NaN/Inf coordinates never enter the buffer and are never kept.
    *
    * Streaming mode (default): each scan is judged as it arrives. Batch mode (setBatchMode):
    * the paper's schedule, where the buffer fills with M scans, is judged as a whole, released
    * and emptied; see setBatchMode().
    */
  template <typename PointT>
  class TemporalProbabilisticRadiusFilter : public pcl::FilterIndices<PointT>
  {
    protected:
      using PointCloud = typename pcl::FilterIndices<PointT>::PointCloud;

    public:
      using Ptr = std::shared_ptr<TemporalProbabilisticRadiusFilter<PointT> >;
      using ConstPtr = std::shared_ptr<const TemporalProbabilisticRadiusFilter<PointT> >;
      using Searcher = pcl::search::Search<pcl::PointXYZ>;

      /** \brief Constructor.
        * \param[in] extract_removed_indices set to true to retrieve the removed indices
        */
      explicit TemporalProbabilisticRadiusFilter (bool extract_removed_indices = false);

      /** \brief Set the radius r in metres (> 0, default 1.5). */
      void setRadiusSearch (double radius);
      /** \brief Get the radius r in metres. */
      double getRadiusSearch () const { return radius_; }

      /** \brief Set K, the neighbour rank whose distance decides (>= 1, default 2). */
      void setMinNeighborsInRadius (int k);
      /** \brief Get K. */
      int getMinNeighborsInRadius () const { return k_; }

      /** \brief Set the sigmoid softness beta in metres (>= 0). Default: 0.15 r, following r. */
      void setBeta (double beta);
      /** \brief Get beta in metres (0.15 r unless set). */
      double getBeta () const { return beta_ < 0.0 ? 0.15 * radius_ : beta_; }

      /** \brief Set the minimum keep probability p_floor in [0, 1] (default 0.02). */
      void setProbabilityFloor (double p_floor);
      /** \brief Get p_floor. */
      double getProbabilityFloor () const { return p_floor_; }

      /** \brief Set M, the number of scans in the transient buffer (>= 1, default 2). */
      void setBufferScans (std::size_t scans);
      /** \brief Get M. */
      std::size_t getBufferScans () const { return buffer_.capacity (); }

      /** \brief Derive M from a buffer duration, enforcing Eq. 4-6 of the paper.
        *
        * Requires alpha_min / f_scan <= tau <= tau_n, then sets M = floor(tau f_scan) (tau is
        * rounded to the scan period within 1e-6 s), the largest whole number of scans that fits.
        * \throws std::invalid_argument with the violated bound otherwise.
        */
      void setBufferDuration (double tau, double scan_rate_hz, double noise_lifetime = 0.26,
                              double alpha_min = 0.7);

      /** \brief Batch mode (the paper's schedule): scans are held until M have arrived, then all
        * of them are judged against the whole buffer and the buffer is emptied.
        *
        * filter() returns the current scan's decisions on a releasing call and nothing (every
        * point held, none removed) otherwise; isReleased() tells which, and getReleasedIndices()
        * gives the kept indices of every scan of the released batch, oldest first.
        */
      void setBatchMode (bool batch) { batch_mode_ = batch; }
      /** \brief Batch mode, end of a sequence: judge the scans held in a partial batch now.
        * \return true when there were any; the decisions are in getReleasedIndices().
        */
      bool flushBatch ();

      /** \brief True when batch mode is on. */
      bool getBatchMode () const { return batch_mode_; }

      /** \brief True when the last filter() call released a batch (always true when streaming). */
      bool isReleased () const { return released_; }
      /** \brief Kept indices (negative setting applied) of each scan judged by the last call. */
      const std::vector<pcl::Indices> &getReleasedIndices () const { return released_indices_; }
      /** \brief Sequence numbers of the scans judged by the last call. */
      const std::vector<std::uint64_t> &getReleasedSequences () const { return released_sequences_; }

      /** \brief Provide a pcl neighbour search, rebuilt over the concatenated buffer every scan
        * (a (K+1)-NN search per point: the paper's rule written on a pcl searcher).
        *
        * By default (no searcher, or a null one) the filter uses its own exact path: one voxel
        * hash grid per buffered scan, built once when the scan enters the buffer and dropped when
        * it leaves, and a K-th neighbour search bounded by the distance beyond which the decision
        * cannot change. Both paths give bit-identical decisions.
        */
      void setSearchMethod (const typename Searcher::Ptr &searcher) { searcher_ = searcher; }
      /** \brief The pcl neighbour search in use; null on the default (grid) path. */
      typename Searcher::Ptr getSearchMethod () const { return searcher_; }

      /** \brief Worker threads for the neighbour searches (default 1; 0 = all cores). The
        * decisions do not depend on it. Used by the default path only. */
      void setNumberOfThreads (unsigned threads) { threads_ = threads; }
      /** \brief Worker threads setting. */
      unsigned getNumberOfThreads () const { return threads_; }

      /** \brief Where the last filter() call spent its time (the paper's Table IV rows), ms. */
      struct Timings
      {
        double buffer_update_ms = 0.0;        ///< copying the scan in, dropping the oldest
        double buffer_construction_ms = 0.0;  ///< building the neighbour search over the buffer (grid path: the new scan's grid)
        double search_ms = 0.0;               ///< K-th neighbour searches and decisions
      };
      /** \brief Timings of the last filter() call. */
      const Timings &getLastTimings () const { return timings_; }

      /** \brief Empty the buffer and restart the sequence numbers at 0. */
      void reset ();

      /** \brief Sequence number the next filter() call will use. */
      std::uint64_t getNextSequence () const { return next_sequence_; }

      /** \brief Eq. 2: p_keep for a squared K-th neighbour distance. */
      static double keepProbability (double d2, double radius, double beta, double p_floor);

      /** \brief The deterministic h(s, i) in [0, 1) of Eq. 3.
        *
        * x = (s << 32) XOR i (i as uint32), then SplitMix64's finaliser (Steele et al. 2014):
        * z = x + 0x9E3779B97F4A7C15; z = (z ^ z>>30) * 0xBF58476D1CE4E5B9;
        * z = (z ^ z>>27) * 0x94D049BB133111EB; z ^= z>>31; h = (z >> 11) * 2^-53.
        */
      static double hash (std::uint64_t sequence, std::uint32_t index);

    protected:
      using pcl::PCLBase<PointT>::input_;
      using pcl::PCLBase<PointT>::indices_;
      using pcl::Filter<PointT>::filter_name_;
      using pcl::Filter<PointT>::getClassName;
      using pcl::Filter<PointT>::removed_indices_;
      using pcl::Filter<PointT>::extract_removed_indices_;
      using pcl::FilterIndices<PointT>::negative_;

      void
      applyFilter (pcl::Indices &indices) override;

    private:
      /** Judge the listed input indices of buffered scan j; kept ones go to kept, others to removed. */
      void releaseBatch ();
      void judgeScan (std::size_t j, const pcl::Indices &candidates, std::size_t input_size,
                      pcl::Indices &kept, pcl::Indices *removed);
      /** Grid path: make grids_ hold one grid per buffered scan, building only new scans. */
      void syncGrids ();
      void judgeScanGrid (std::size_t j, const pcl::Indices &candidates, std::size_t input_size,
                          pcl::Indices &kept, pcl::Indices *removed);

      double radius_ = 1.5;
      int k_ = 2;
      double beta_ = -1.0;
      double p_floor_ = 0.02;
      bool batch_mode_ = false;

      ScanBuffer buffer_;
      std::vector<pcl::Indices> pending_candidates_;   // batch mode: judged indices per buffered scan
      std::vector<std::size_t> pending_sizes_;         // batch mode: input size per buffered scan
      std::uint64_t next_sequence_ = 0;
      typename Searcher::Ptr searcher_;

      Timings timings_;
      bool batch_released_ = false;
      pcl::Indices last_removed_;
      bool released_ = false;
      std::vector<pcl::Indices> released_indices_;
      // Index vectors of earlier releases, kept with their capacity so a steady stream of scans
      // does not allocate.
      std::vector<pcl::Indices> spare_indices_;
      void
      recycleReleased ()
      {
        for (auto &v : released_indices_)
        {
          v.clear ();
          spare_indices_.push_back (std::move (v));
        }
        released_indices_.clear ();
      }
      pcl::Indices &
      takeReleased ()
      {
        if (spare_indices_.empty ())
          released_indices_.emplace_back ();
        else
        {
          released_indices_.push_back (std::move (spare_indices_.back ()));
          spare_indices_.pop_back ();
        }
        return released_indices_.back ();
      }
      std::vector<std::uint64_t> released_sequences_;

      // Scratch reused across calls so a steady stream does not allocate per scan.
      std::vector<pcl::PointXYZ, Eigen::aligned_allocator<pcl::PointXYZ> > scratch_points_;
      pcl::Indices scratch_source_;
      std::vector<int> position_;
      pcl::Indices nn_indices_;
      std::vector<float> nn_dists_;

      // Grid path: a pool of per-scan grids tagged with their scan's sequence number.
      unsigned threads_ = 1;
      detail::TprfRule rule_;
      std::vector<VoxelGridIndex> grids_;
      std::vector<std::uint64_t> grid_sequence_;
      std::vector<double> grid_cell_;        // < 0: free
      std::vector<const VoxelGridIndex *> grid_order_;
      std::vector<std::uint8_t> need_, keep_;
  };
}

#if defined(ARCFILTER_NO_PRECOMPILE) || defined(PCL_NO_PRECOMPILE)
#include <arcfilter/filters/impl/temporal_probabilistic_radius_filter.hpp>
#endif
