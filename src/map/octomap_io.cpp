#include <arcfilter/impl/file_name.hpp>
#include <arcfilter/impl/mute_stderr.hpp>
#include <arcfilter/map/octomap_io.h>

#include <filesystem>
#include <stdexcept>

namespace fs = std::filesystem;

namespace arcfilter
{
  std::unique_ptr<octomap::OcTree>
  readOctoMap (const std::string &path)
  {
    std::error_code ec;
    if (!fs::is_regular_file (path, ec))
      throw std::runtime_error (path + ": no such map file");
    detail::MuteStderr mute;
    if (detail::lowerExtension (path) == ".ot")
    {
      std::unique_ptr<octomap::AbstractOcTree> t (octomap::AbstractOcTree::read (path));
      if (auto *o = dynamic_cast<octomap::OcTree *> (t.get ()))
      {
        t.release ();
        return std::unique_ptr<octomap::OcTree> (o);
      }
      throw std::runtime_error (path + ": not a readable .ot OcTree map");
    }
    std::unique_ptr<octomap::OcTree> t (new octomap::OcTree (1.0));
    if (!t->readBinary (path))
      throw std::runtime_error (path + ": not a readable .bt OcTree map");
    return t;
  }
}
