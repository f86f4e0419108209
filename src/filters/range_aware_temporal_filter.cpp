// Compiles PCL's templates (FilterIndices) for arcfilter::PointXYZIL too.
#define PCL_NO_PRECOMPILE
#include <arcfilter/point_types.h>
#include <arcfilter/filters/range_aware_temporal_filter.h>
#include <arcfilter/filters/impl/range_aware_temporal_filter.hpp>
#include <arcfilter/impl/instantiate.hpp>

ARCFILTER_INSTANTIATE (RangeAwareTemporalFilter, ARCFILTER_POINT_TYPES)
