#include <arcfilter/io/atomic_file.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <unistd.h>

namespace arcfilter
{
  void
  writeTextFileAtomic (const std::string &path, const std::string &text)
  {
    namespace fs = std::filesystem;
    const fs::path target (path);
    fs::path dir = target.parent_path ();
    if (dir.empty ())
      dir = ".";
    std::error_code ec;
    if (fs::is_directory (target, ec))
      throw std::runtime_error (path + ": is a directory");
    const fs::path tmp = dir / ("." + target.filename ().string () + ".tmp-" + std::to_string (::getpid ()));
    bool ok;
    {
      std::ofstream f (tmp, std::ios::binary | std::ios::trunc);
      if (!f)
        throw std::runtime_error (path + ": cannot create file: " + std::strerror (errno));
      f << text;
      f.flush ();
      ok = f.good ();
    }
    if (!ok)
    {
      fs::remove (tmp, ec);
      throw std::runtime_error (path + ": cannot write (disk full?)");
    }
    fs::rename (tmp, target, ec);
    if (ec)
    {
      fs::remove (tmp, ec);
      throw std::runtime_error (path + ": cannot move into place: " + ec.message ());
    }
  }
}
