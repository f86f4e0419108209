#pragma once

#include <type_traits>

#include <pcl/filters/filter_indices.h>
#include <pcl/search/search.h>
#include <pcl/type_traits.h>

namespace arcfilter
{
  /** \brief Low-Intensity Outlier Removal (Park, Park and Kim, "Fast and Accurate Desnowing
    * Algorithm for LiDAR Point Clouds", IEEE Access 8, 2020, doi:10.1109/ACCESS.2020.3020266).
    *
    * Two steps:
    *  1. intensity filtering: a point whose intensity is below the threshold I_thr is a
    *     candidate; a point at or above it is always kept;
    *  2. radius inlier saving: a candidate is kept anyway when at least K other points of the
    *     input lie within r (the ROR rule, squared float distance <= r^2); otherwise removed.
    *
    * Threshold: fixed (default 10, the value the arc paper's comparison used) or, with
    * setRangeDependentThreshold(), the range-equation form of the original,
    *
    *   I_thr(R) = I_ref * (R_ref / R)^2   for R < R_detect,  no candidate for R >= R_detect,
    *
    * where R is the distance to the cloud's sensor_origin_: received intensity of a diffuse
    * target falls as 1/R^2, so a fixed threshold removes ever more far real returns. I_ref is the
    * threshold at R_ref (defaults: the fixed threshold at 1 m) and R_detect the range beyond which
    * airborne particles no longer return (71.2 m in public re-implementations of LIOR; the paper's
    * own constants are sensor-specific and should be calibrated for the sensor at hand).
    *
    * PointT must have an `intensity` field (a compile-time error otherwise). NaN/Inf points are
    * never kept.
    */
  template <typename PointT>
  class LIOR : public pcl::FilterIndices<PointT>
  {
    static_assert (pcl::traits::has_intensity_v<PointT>,
                   "arcfilter::LIOR needs a point type with an 'intensity' field");

    protected:
      using PointCloud = typename pcl::FilterIndices<PointT>::PointCloud;
      using SearcherPtr = typename pcl::search::Search<PointT>::Ptr;

    public:
      using Ptr = std::shared_ptr<LIOR<PointT> >;
      using ConstPtr = std::shared_ptr<const LIOR<PointT> >;

      /** \brief Constructor.
        * \param[in] extract_removed_indices set to true to retrieve the removed indices
        */
      explicit LIOR (bool extract_removed_indices = false)
        : pcl::FilterIndices<PointT> (extract_removed_indices)
      {
        filter_name_ = "LIOR";
      }

      /** \brief Set the fixed intensity threshold (default 10); also I_ref of the range form. */
      inline void setIntensityThreshold (float threshold) { intensity_threshold_ = threshold; }
      /** \brief Get the fixed intensity threshold. */
      inline float getIntensityThreshold () const { return intensity_threshold_; }

      /** \brief Use I_thr(R) = I_ref (R_ref / R)^2 below \a detection_range metres, none beyond. */
      inline void
      setRangeDependentThreshold (bool enable, double reference_range = 1.0, double detection_range = 71.2)
      {
        range_dependent_ = enable;
        reference_range_ = reference_range;
        detection_range_ = detection_range;
      }
      /** \brief True when the range-dependent threshold is used. */
      inline bool getRangeDependentThreshold () const { return range_dependent_; }

      /** \brief Threshold in force at range R metres. */
      float thresholdAt (double range) const;

      /** \brief Set the radius r of radius inlier saving, metres (default 1.5). */
      inline void setRadiusSearch (double radius) { search_radius_ = radius; }
      /** \brief Get r. */
      inline double getRadiusSearch () const { return search_radius_; }

      /** \brief Set K, the neighbours within r that save a candidate (default 2). */
      inline void setMinNeighborsInRadius (int min_neighbors) { min_neighbors_ = min_neighbors; }
      /** \brief Get K. */
      inline int getMinNeighborsInRadius () const { return min_neighbors_; }

      /** \brief Provide the neighbour search to use (default: a pcl::search::KdTree). */
      inline void setSearchMethod (const SearcherPtr &searcher) { searcher_ = searcher; }
      /** \brief Get the neighbour search in use. */
      inline SearcherPtr getSearchMethod () const { return searcher_; }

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
      float intensity_threshold_ = 10.f;
      bool range_dependent_ = false;
      double reference_range_ = 1.0;
      double detection_range_ = 71.2;
      double search_radius_ = 1.5;
      int min_neighbors_ = 2;
      SearcherPtr searcher_;
  };
}

#if defined(ARCFILTER_NO_PRECOMPILE) || defined(PCL_NO_PRECOMPILE)
#include <arcfilter/filters/impl/lior.hpp>
#endif
