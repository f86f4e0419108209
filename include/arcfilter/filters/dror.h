#pragma once

#include <cmath>

#include <pcl/filters/filter_indices.h>
#include <pcl/search/search.h>

namespace arcfilter
{
  /** \brief Dynamic Radius Outlier Removal (Charron, Phillips and Waslander, "De-noising of Lidar
    * Point Clouds Corrupted by Snowfall", CRV 2018).
    *
    * A fixed radius is too large near the sensor and too small far away, because the spacing of
    * a spinning lidar's returns grows linearly with range. DROR scales the search radius with the
    * distance of the point from the sensor:
    *
    *   r_p = sqrt(x_s^2 + y_s^2)                  horizontal range in the sensor frame
    *   SR  = max(beta_d * r_p * alpha, SR_min)    search radius
    *   kept <=> |{q in cloud : |q - p| <= SR}| >= k_min    (the count includes p itself)
    *
    * with alpha the horizontal angular resolution (rad), so r_p * alpha is the expected spacing of
    * consecutive returns on one ring and beta_d a multiplier. Published parameters (the authors'
    * code, `lidar_snow_removal`): beta_d = 3, alpha = 0.16 deg (their HDL-32E at 10 Hz; 0.2 deg for
    * a VLP-16 at 10 Hz, the default here), SR_min = 0.04 m, k_min = 3 (self included, i.e. two
    * other points). The authors' code applies SR_min only when r_p < SR_min; the paper's formula
    * (the max) is implemented here; the two differ only for r_p < SR_min / (beta_d alpha).
    *
    * The sensor-frame coordinates are (q^-1 (p - o)) with o = sensor_origin_ and
    * q = sensor_orientation_ of the input cloud, so world-frame clouds work when those are set.
    * A point with a NaN/Inf coordinate is never kept (also with setNegative(true)) and is never
    * a neighbour. Neighbours are looked up among all finite input points; only setIndices() are
    * judged. Decisions do not depend on the order of the points.
    */
  template <typename PointT>
  class DROR : public pcl::FilterIndices<PointT>
  {
    protected:
      using PointCloud = typename pcl::FilterIndices<PointT>::PointCloud;
      using SearcherPtr = typename pcl::search::Search<PointT>::Ptr;

    public:
      using Ptr = std::shared_ptr<DROR<PointT> >;
      using ConstPtr = std::shared_ptr<const DROR<PointT> >;

      /** \brief Constructor.
        * \param[in] extract_removed_indices set to true to retrieve the removed indices
        */
      explicit DROR (bool extract_removed_indices = false)
        : pcl::FilterIndices<PointT> (extract_removed_indices)
      {
        filter_name_ = "DROR";
      }

      /** \brief Set beta_d, the radius multiplier (> 0, default 3). */
      inline void setRadiusMultiplier (double beta_d) { beta_d_ = beta_d; }
      /** \brief Get beta_d. */
      inline double getRadiusMultiplier () const { return beta_d_; }

      /** \brief Set alpha, the horizontal angular resolution in radians (> 0, default 0.2 deg). */
      inline void setAzimuthResolution (double alpha_rad) { alpha_ = alpha_rad; }
      /** \brief Get alpha in radians. */
      inline double getAzimuthResolution () const { return alpha_; }

      /** \brief Set SR_min in metres (>= 0, default 0.04). */
      inline void setMinSearchRadius (double sr_min) { sr_min_ = sr_min; }
      /** \brief Get SR_min in metres. */
      inline double getMinSearchRadius () const { return sr_min_; }

      /** \brief Set k_min, points needed within SR, the point itself included (>= 1, default 3). */
      inline void setMinNeighbors (int k_min) { k_min_ = k_min; }
      /** \brief Get k_min. */
      inline int getMinNeighbors () const { return k_min_; }

      /** \brief The search radius SR for a horizontal sensor range r_p (metres). */
      inline double searchRadius (double r_p) const { return std::max (beta_d_ * r_p * alpha_, sr_min_); }

      /** \brief Provide a pcl neighbour search (default: pcl::search::KdTree over the finite points). */
      inline void setSearchMethod (const SearcherPtr &searcher) { searcher_ = searcher; }
      /** \brief The pcl neighbour search set by the user, or null. */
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
      double beta_d_ = 3.0;
      double alpha_ = 0.2 * M_PI / 180.0;
      double sr_min_ = 0.04;
      int k_min_ = 3;
      SearcherPtr searcher_;
  };
}

#if defined(ARCFILTER_NO_PRECOMPILE) || defined(PCL_NO_PRECOMPILE)
#include <arcfilter/filters/impl/dror.hpp>
#endif
