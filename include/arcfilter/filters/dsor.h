#pragma once

#include <pcl/filters/filter_indices.h>
#include <pcl/search/search.h>

namespace arcfilter
{
  /** \brief Dynamic Statistical Outlier Removal (Kurup and Bos, "DSOR: A Scalable Statistical
    * Filter for Removing Falling Snow from LiDAR Point Clouds in Severe Winter Weather", 2021).
    *
    * PCL's statistical outlier removal with a threshold that grows with range:
    *
    *   d_i   = mean distance from p_i to its k - 1 nearest other points (k counts p_i itself)
    *   mu, sigma = mean and sample standard deviation (N - 1) of d_i over the judged points
    *   T     = mu + s * sigma                          global threshold
    *   r_i   = |p_i - o|                               3-D range from the sensor origin o
    *   T_d   = T * r_mul * r_i                         dynamic threshold
    *   kept <=> d_i < T_d
    *
    * Published parameters (the authors' code): k = 5 (self included, so 4 other points),
    * s = 0.01, r_mul = 0.05. o is the input's sensor_origin_ (range is rotation invariant).
    * A point with fewer than k - 1 finite neighbours gets d_i = +inf (removed) and does not enter
    * mu and sigma. A point with a NaN/Inf coordinate is never kept (also with setNegative(true)).
    */
  template <typename PointT>
  class DSOR : public pcl::FilterIndices<PointT>
  {
    protected:
      using PointCloud = typename pcl::FilterIndices<PointT>::PointCloud;
      using SearcherPtr = typename pcl::search::Search<PointT>::Ptr;

    public:
      using Ptr = std::shared_ptr<DSOR<PointT> >;
      using ConstPtr = std::shared_ptr<const DSOR<PointT> >;

      /** \brief Constructor.
        * \param[in] extract_removed_indices set to true to retrieve the removed indices
        */
      explicit DSOR (bool extract_removed_indices = false)
        : pcl::FilterIndices<PointT> (extract_removed_indices)
      {
        filter_name_ = "DSOR";
      }

      /** \brief Set k, the neighbourhood size including the point itself (>= 2, default 5). */
      inline void setMeanK (int k) { k_ = k; }
      /** \brief Get k. */
      inline int getMeanK () const { return k_; }

      /** \brief Set s, the standard deviation multiplier (default 0.01). */
      inline void setStddevMulThresh (double s) { s_ = s; }
      /** \brief Get s. */
      inline double getStddevMulThresh () const { return s_; }

      /** \brief Set r_mul, the range multiplier of the threshold (> 0, default 0.05 per metre). */
      inline void setRangeMultiplier (double r_mul) { r_mul_ = r_mul; }
      /** \brief Get r_mul. */
      inline double getRangeMultiplier () const { return r_mul_; }

      /** \brief Provide a pcl neighbour search (default: pcl::search::KdTree over the finite points). */
      inline void setSearchMethod (const SearcherPtr &searcher) { searcher_ = searcher; }
      /** \brief The pcl neighbour search set by the user, or null. */
      inline SearcherPtr getSearchMethod () const { return searcher_; }

      /** \brief The global threshold T = mu + s sigma of the last filter() call. */
      inline double getGlobalThreshold () const { return threshold_; }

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
      int k_ = 5;
      double s_ = 0.01;
      double r_mul_ = 0.05;
      double threshold_ = 0.0;
      SearcherPtr searcher_;
  };
}

#if defined(ARCFILTER_NO_PRECOMPILE) || defined(PCL_NO_PRECOMPILE)
#include <arcfilter/filters/impl/dsor.hpp>
#endif
