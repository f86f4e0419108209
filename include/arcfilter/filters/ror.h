#pragma once

#include <pcl/filters/filter_indices.h>
#include <pcl/search/search.h>

#include <arcfilter/filters/voxel_grid_index.h>

namespace arcfilter
{
  /** \brief Radius Outlier Removal: a point is kept when at least K other points lie within r.
    *
    * Same decisions as `pcl::RadiusOutlierRemoval` for every finite point (a neighbour counts
    * when its squared distance, computed in float, is <= r^2). Unlike PCL, a point with a NaN or
    * Inf coordinate is never part of the output, with or without `setNegative (true)`; it is
    * listed among the removed indices. Neighbours are looked up in the whole input cloud; only
    * the points named by `setIndices` are judged.
    */
  template <typename PointT>
  class ROR : public pcl::FilterIndices<PointT>
  {
    protected:
      using PointCloud = typename pcl::FilterIndices<PointT>::PointCloud;
      using SearcherPtr = typename pcl::search::Search<PointT>::Ptr;

    public:
      using Ptr = std::shared_ptr<ROR<PointT> >;
      using ConstPtr = std::shared_ptr<const ROR<PointT> >;

      /** \brief Constructor.
        * \param[in] extract_removed_indices set to true to retrieve the removed indices
        */
      explicit ROR (bool extract_removed_indices = false)
        : pcl::FilterIndices<PointT> (extract_removed_indices)
      {
        filter_name_ = "ROR";
      }

      /** \brief Set the search radius r in metres (must be > 0). */
      inline void setRadiusSearch (double radius) { search_radius_ = radius; }
      /** \brief Get the search radius r in metres. */
      inline double getRadiusSearch () const { return search_radius_; }

      /** \brief Set K, the number of other points required within r for a point to be kept. */
      inline void setMinNeighborsInRadius (int min_neighbors) { min_neighbors_ = min_neighbors; }
      /** \brief Get K. */
      inline int getMinNeighborsInRadius () const { return min_neighbors_; }

      /** \brief Provide a pcl neighbour search to use instead of the default path.
        *
        * Default (none set): an unorganized cloud goes through a voxel hash grid with cells of
        * edge r and an early exit at the K-th neighbour found within r; an organized cloud uses
        * pcl::search::OrganizedNeighbor, as pcl::RadiusOutlierRemoval does. Same decisions.
        */
      inline void setSearchMethod (const SearcherPtr &searcher) { searcher_ = searcher; }
      /** \brief Get the pcl neighbour search in use (null on the grid path). */
      inline SearcherPtr getSearchMethod () const { return searcher_; }

      /** \brief Worker threads of the grid path (default 1; 0 = all cores); decisions do not depend on it. */
      inline void setNumberOfThreads (unsigned threads) { threads_ = threads; }
      /** \brief Worker threads setting. */
      inline unsigned getNumberOfThreads () const { return threads_; }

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
      double search_radius_ = 1.5;
      int min_neighbors_ = 2;
      SearcherPtr searcher_;
      unsigned threads_ = 1;
      VoxelGridIndex grid_;
      std::vector<float> xyz_;
      std::vector<std::uint32_t> ids_;
      std::vector<std::uint8_t> need_, keep_;
  };
}

#if defined(ARCFILTER_NO_PRECOMPILE) || defined(PCL_NO_PRECOMPILE)
#include <arcfilter/filters/impl/ror.hpp>
#endif
