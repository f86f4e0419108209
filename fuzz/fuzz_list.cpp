// libFuzzer target: the list-file parser (one PCD path per line).
#include <arcfilter/io/sequence_reader.h>

#include <cstdint>
#include <string>

extern "C" int
LLVMFuzzerTestOneInput (const std::uint8_t *data, std::size_t size)
{
  try
  {
    (void) arcfilter::SequenceReader::parseList (std::string (reinterpret_cast<const char *> (data), size), "base");
  }
  catch (const arcfilter::InputError &)
  {
  }
  return 0;
}
