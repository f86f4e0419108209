// A user's code written against the flat include paths of arcfilter 0.1.
#include <arcfilter/range_aware_temporal_filter.h>
#include <arcfilter/ror.h>
#include <arcfilter/sequence_reader.h>

#include <pcl/point_types.h>

int main ()
{
  arcfilter::ROR<pcl::PointXYZ> ror;
  arcfilter::RangeAwareTemporalFilter<pcl::PointXYZ> ratf;
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud (new pcl::PointCloud<pcl::PointXYZ>);
  cloud->push_back (pcl::PointXYZ (0.f, 0.f, 0.f));
  ror.setInputCloud (cloud);
  pcl::Indices kept;
  ror.filter (kept);
  return kept.empty () && arcfilter::SequenceReader::naturalLess ("2", "10") ? 0 : 1;
}
