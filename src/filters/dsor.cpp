// Compiles PCL's templates (search, kd-tree, FilterIndices) for arcfilter::PointXYZIL too.
#define PCL_NO_PRECOMPILE
#include <arcfilter/point_types.h>
#include <arcfilter/filters/dsor.h>
#include <arcfilter/filters/impl/dsor.hpp>
#include <arcfilter/impl/instantiate.hpp>

ARCFILTER_INSTANTIATE (DSOR, ARCFILTER_POINT_TYPES)
