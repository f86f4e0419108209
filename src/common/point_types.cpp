// PCL precompiles its templates for its own point types only. Instantiate the pieces a user of
// arcfilter::PointXYZIL touches through arcfilter's filters, so that type works without
// PCL_NO_PRECOMPILE in the user's code.
#define PCL_NO_PRECOMPILE
#include <arcfilter/point_types.h>

#include <pcl/impl/pcl_base.hpp>
#include <pcl/filters/impl/filter_indices.hpp>
#include <pcl/kdtree/impl/kdtree_flann.hpp>
#include <pcl/search/impl/kdtree.hpp>
#include <pcl/search/impl/organized.hpp>

template class PCL_EXPORTS pcl::PCLBase<arcfilter::PointXYZIL>;
template class PCL_EXPORTS pcl::FilterIndices<arcfilter::PointXYZIL>;
template class PCL_EXPORTS pcl::KdTreeFLANN<arcfilter::PointXYZIL>;
template class PCL_EXPORTS pcl::search::KdTree<arcfilter::PointXYZIL>;
template class PCL_EXPORTS pcl::search::OrganizedNeighbor<arcfilter::PointXYZIL>;
