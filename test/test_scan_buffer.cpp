#include <arcfilter/filters/scan_buffer.h>

#include <stdexcept>

#include <gtest/gtest.h>

namespace
{
  using Points = std::vector<pcl::PointXYZ, Eigen::aligned_allocator<pcl::PointXYZ> >;
  Points
  line (std::size_t n, float x0)
  {
    Points p;
    for (std::size_t i = 0; i < n; ++i)
      p.emplace_back (x0 + static_cast<float> (i), 0.f, 0.f);
    return p;
  }
  pcl::Indices
  iota (std::size_t n)
  {
    pcl::Indices v (n);
    for (std::size_t i = 0; i < n; ++i)
      v[i] = static_cast<pcl::index_t> (i);
    return v;
  }
}

TEST (ScanBuffer, KeepsTheLastMScansInOrder)
{
  arcfilter::ScanBuffer b (2);
  EXPECT_TRUE (b.empty ());
  b.push (0, line (3, 0.f), iota (3));
  b.push (1, line (2, 100.f), iota (2));
  EXPECT_TRUE (b.full ());
  ASSERT_EQ (b.cloud ()->size (), 5u);
  b.push (2, line (4, 200.f), iota (4));
  ASSERT_EQ (b.size (), 2u);
  EXPECT_EQ (b.scan (0).sequence, 1u);
  EXPECT_EQ (b.newest ().sequence, 2u);
  EXPECT_EQ (b.scan (1).offset, 2u);
  ASSERT_EQ (b.cloud ()->size (), 6u);
  EXPECT_EQ ((*b.cloud ())[0].x, 100.f);
  EXPECT_EQ ((*b.cloud ())[2].x, 200.f);
  // The size stays bounded however long the stream runs.
  for (std::uint64_t s = 3; s < 200; ++s)
    b.push (s, line (4, 0.f), iota (4));
  EXPECT_EQ (b.cloud ()->size (), 8u);
  b.setCapacity (1);
  EXPECT_EQ (b.cloud ()->size (), 4u);
  EXPECT_EQ (b.newest ().sequence, 199u);
  b.clear ();
  EXPECT_TRUE (b.cloud ()->empty ());
  EXPECT_THROW (b.setCapacity (0), std::invalid_argument);
  EXPECT_THROW (b.push (0, line (2, 0.f), iota (3)), std::invalid_argument);
}
