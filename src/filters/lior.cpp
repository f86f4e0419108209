// Compiles PCL's templates (search, kd-tree, FilterIndices) for arcfilter::PointXYZIL too.
#define PCL_NO_PRECOMPILE
#include <arcfilter/point_types.h>
#include <arcfilter/filters/lior.h>
#include <arcfilter/filters/impl/lior.hpp>
#include <arcfilter/impl/instantiate.hpp>

ARCFILTER_INSTANTIATE (LIOR, ARCFILTER_INTENSITY_POINT_TYPES)
