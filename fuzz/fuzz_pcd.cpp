// libFuzzer target: PCD ingestion as the sequence reader does it (parse, validate, convert,
// bring to the world frame).
#include <arcfilter/io/sequence_reader.h>

#include <cstdint>
#include <string>

extern "C" int
LLVMFuzzerTestOneInput (const std::uint8_t *data, std::size_t size)
{
  arcfilter::Scan scan;
  try
  {
    arcfilter::SequenceReader::parseScan (std::string (reinterpret_cast<const char *> (data), size), "fuzz.pcd", scan);
    pcl::PointCloud<arcfilter::PointXYZIL> world;
    arcfilter::toWorldFrame (scan, false, world);
  }
  catch (const arcfilter::InputError &)
  {
  }
  return 0;
}
