// Compiles PCL's templates (search, kd-tree, FilterIndices) for arcfilter::PointXYZIL too.
#define PCL_NO_PRECOMPILE
#include <arcfilter/point_types.h>
#include <arcfilter/filters/dror.h>
#include <arcfilter/filters/impl/dror.hpp>
#include <arcfilter/impl/instantiate.hpp>

ARCFILTER_INSTANTIATE (DROR, ARCFILTER_POINT_TYPES)
