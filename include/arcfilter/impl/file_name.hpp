#pragma once

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <string>

namespace arcfilter
{
  namespace detail
  {
    /** The extension of \a p in lower case, with its dot (".pcd"): file types are told apart
      * without case, as users name files "SCAN.PCD" or "map.OT". */
    inline std::string
    lowerExtension (const std::filesystem::path &p)
    {
      std::string e = p.extension ().string ();
      std::transform (e.begin (), e.end (), e.begin (), [] (unsigned char c) { return std::tolower (c); });
      return e;
    }
  }
}
