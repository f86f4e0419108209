// libFuzzer target: the KITTI / TUM pose-file parser.
#include <arcfilter/io/pose_file.h>

#include <cstdint>
#include <stdexcept>
#include <string>

extern "C" int
LLVMFuzzerTestOneInput (const std::uint8_t *data, std::size_t size)
{
  const std::string text (reinterpret_cast<const char *> (data), size);
  for (auto format : {arcfilter::PoseFormat::Auto, arcfilter::PoseFormat::Kitti, arcfilter::PoseFormat::Tum})
  {
    try
    {
      for (const auto &p : arcfilter::parsePoses (text, "fuzz.txt", format))
        (void) p.transform ();
    }
    catch (const std::runtime_error &)
    {
    }
  }
  return 0;
}
