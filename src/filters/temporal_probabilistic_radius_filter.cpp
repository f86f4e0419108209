// Compiles PCL's templates (search, kd-tree, FilterIndices) for arcfilter::PointXYZIL too.
#define PCL_NO_PRECOMPILE
#include <arcfilter/point_types.h>
#include <arcfilter/filters/temporal_probabilistic_radius_filter.h>
#include <arcfilter/filters/impl/temporal_probabilistic_radius_filter.hpp>
#include <arcfilter/impl/instantiate.hpp>

ARCFILTER_INSTANTIATE (TemporalProbabilisticRadiusFilter, ARCFILTER_POINT_TYPES)
