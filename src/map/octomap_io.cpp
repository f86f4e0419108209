#include <arcfilter/impl/file_name.hpp>
#include <arcfilter/impl/mute_stderr.hpp>
#include <arcfilter/io/atomic_file.h>
#include <arcfilter/map/octomap_io.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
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

  std::string
  mapOriginPath (const std::string &map_path)
  {
    return map_path + ".origin";
  }

  void
  writeMapOrigin (const std::string &map_path, const Eigen::Vector3d &origin)
  {
    // %.17g: the origin reads back as the same doubles.
    char line[128];
    std::snprintf (line, sizeof line, "%.17g %.17g %.17g\n", origin.x (), origin.y (), origin.z ());
    writeTextFileAtomic (mapOriginPath (map_path),
                         "# arcfilter: the map's coordinates are world - origin; origin x y z, m\n" + std::string (line));
  }

  Eigen::Vector3d
  readMapOrigin (const std::string &map_path)
  {
    const std::string path = mapOriginPath (map_path);
    std::error_code ec;
    if (!fs::exists (path, ec))
      return Eigen::Vector3d::Zero ();
    std::ifstream in (path);
    std::string line;
    while (std::getline (in, line))
    {
      if (line.empty () || line[0] == '#')
        continue;
      std::istringstream words (line);
      double v[3];
      std::string extra;
      if (!(words >> v[0] >> v[1] >> v[2]) || (words >> extra) || !std::isfinite (v[0]) || !std::isfinite (v[1]) ||
          !std::isfinite (v[2]))
        break;
      return Eigen::Vector3d (v[0], v[1], v[2]);
    }
    throw std::runtime_error (path + ": not a map origin (one line 'x y z' expected)");
  }
}
