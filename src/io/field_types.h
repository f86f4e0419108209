#pragma once

#include <cstddef>
#include <cstdint>

#include <pcl/PCLPointField.h>

namespace arcfilter
{
  namespace detail
  {
    /** Bytes of one value of a PCLPointField datatype; 0 for an unknown one. */
    inline std::size_t
    typeSize (std::uint8_t datatype)
    {
      switch (datatype)
      {
        case pcl::PCLPointField::INT8: case pcl::PCLPointField::UINT8: return 1;
        case pcl::PCLPointField::INT16: case pcl::PCLPointField::UINT16: return 2;
        case pcl::PCLPointField::INT32: case pcl::PCLPointField::UINT32: case pcl::PCLPointField::FLOAT32: return 4;
        case pcl::PCLPointField::INT64: case pcl::PCLPointField::UINT64: case pcl::PCLPointField::FLOAT64: return 8;
        default: return 0;
      }
    }
  }
}
