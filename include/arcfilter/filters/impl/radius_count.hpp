#pragma once

#include <cmath>
#include <limits>
#include <vector>

#include <pcl/point_cloud.h>
#include <pcl/search/kdtree.h>
#include <pcl/search/organized.h>

namespace arcfilter
{
  namespace detail
  {
    template <typename PointT> inline bool
    isFinitePoint (const PointT &p)
    {
      return std::isfinite (p.x) && std::isfinite (p.y) && std::isfinite (p.z);
    }

    /** Answers "are there at least K other points within r of this input point?" the way
      * pcl::RadiusOutlierRemoval does: a (K+1)-nearest search that includes the query itself,
      * compared on squared float distances. One instance per filter() call, so the scratch
      * vectors are allocated once per cloud rather than once per point. */
    template <typename PointT>
    class RadiusCounter
    {
      public:
        using SearcherPtr = typename pcl::search::Search<PointT>::Ptr;

        RadiusCounter (SearcherPtr &searcher, const typename pcl::PointCloud<PointT>::ConstPtr &cloud,
                       double radius, int min_neighbors)
          : searcher_ (searcher), cloud_ (cloud), k_ (min_neighbors + 1),
            r2_ (radius * radius), nn_indices_ (k_), nn_dists_ (k_)
        {
          if (!searcher_)
          {
            if (cloud->isOrganized ())
              searcher_.reset (new pcl::search::OrganizedNeighbor<PointT> ());
            else
              searcher_.reset (new pcl::search::KdTree<PointT> (false));
          }
          searcher_->setInputCloud (cloud_);
        }

        bool
        hasEnoughNeighbors (pcl::index_t index)
        {
          if (k_ <= 1)
            return true;
          const int found = searcher_->nearestKSearch (index, k_, nn_indices_, nn_dists_);
          return found == k_ && !(r2_ < nn_dists_[k_ - 1]);
        }

      private:
        SearcherPtr &searcher_;
        typename pcl::PointCloud<PointT>::ConstPtr cloud_;
        int k_;
        double r2_;
        pcl::Indices nn_indices_;
        std::vector<float> nn_dists_;
    };
  }
}
