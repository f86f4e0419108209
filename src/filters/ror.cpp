// Compiles PCL's templates (search, kd-tree, FilterIndices) for arcfilter::PointXYZIL too.
#define PCL_NO_PRECOMPILE
#include <arcfilter/point_types.h>
#include <arcfilter/filters/ror.h>
#include <arcfilter/filters/impl/ror.hpp>
#include <arcfilter/impl/instantiate.hpp>

ARCFILTER_INSTANTIATE (ROR, ARCFILTER_POINT_TYPES)
