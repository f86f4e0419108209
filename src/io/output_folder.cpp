#include <arcfilter/io/atomic_file.h>
#include <arcfilter/io/output_folder.h>
#include <arcfilter/io/output_guard.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <fstream>
#include <set>
#include <stdexcept>
#include <sys/file.h>
#include <unistd.h>

namespace fs = std::filesystem;

namespace arcfilter
{
  namespace
  {
    bool
    hidden (const fs::path &relative)
    {
      for (const auto &part : relative)
      {
        const std::string s = part.string ();
        if (!s.empty () && s[0] == '.' && s != "." && s != "..")
          return true;
      }
      return false;
    }

    // A manifest names files inside its folder only: a damaged or hand-edited one must not lead
    // --overwrite outside it.
    bool
    insideFolder (const fs::path &relative)
    {
      if (relative.empty () || relative.is_absolute ())
        return false;
      for (const auto &part : relative)
        if (part == "..")
          return false;
      return true;
    }
  }

  std::vector<fs::path>
  OutputFolder::manifestFiles (const fs::path &dir)
  {
    const fs::path file = dir / kManifestName;
    std::error_code ec;
    if (!fs::exists (file, ec))
      return {};
    std::ifstream in (file, std::ios::binary);
    nlohmann::json j;
    try
    {
      in >> j;
    }
    catch (const std::exception &)
    {
      throw std::runtime_error (file.string () + ": not a manifest arcfilter can read (damaged?)");
    }
    std::vector<fs::path> files;
    const auto it = j.find ("files");
    if (!j.is_object () || it == j.end () || !it->is_array ())
      throw std::runtime_error (file.string () + ": not a manifest arcfilter can read (no \"files\" list)");
    for (const auto &f : *it)
    {
      if (!f.is_string () || !insideFolder (f.get<std::string> ()))
        throw std::runtime_error (file.string () + ": names a file outside its folder");
      files.emplace_back (f.get<std::string> ());
    }
    return files;
  }

  OutputFolder::OutputFolder (const fs::path &dir, const std::string &what, const std::string &tool, bool overwrite,
                              const std::vector<fs::path> &names, const std::vector<fs::path> &inputs)
    : dir_ (dir), tool_ (tool), names_ (names)
  {
    const std::string shown = dir.string () + " (" + what + ")";
    std::error_code ec;
    fs::create_directories (dir, ec);
    if (ec || !fs::is_directory (dir))
      throw std::runtime_error (shown + ": cannot create the folder" + (ec ? ": " + ec.message () : ""));

    const fs::path lock = dir / kLockName;
    lock_fd_ = ::open (lock.c_str (), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (lock_fd_ < 0)
      throw std::runtime_error (shown + ": cannot create " + lock.filename ().string () + ": " + std::strerror (errno));
    if (::flock (lock_fd_, LOCK_EX | LOCK_NB) != 0)
    {
      char pid[32] = {0};
      const ssize_t n = ::pread (lock_fd_, pid, sizeof (pid) - 1, 0);
      std::string who = n > 0 ? std::string (pid, static_cast<std::size_t> (n)) : std::string ();
      while (!who.empty () && (who.back () == '\n' || who.back () == ' '))
        who.pop_back ();
      ::close (lock_fd_);
      lock_fd_ = -1;
      throw std::runtime_error (shown + ": another run is writing into it" + (who.empty () ? "" : " (pid " + who + ")") +
                                ": wait for it to end, or choose another folder");
    }
    const std::string me = std::to_string (::getpid ()) + "\n";
    if (::ftruncate (lock_fd_, 0) != 0 || ::pwrite (lock_fd_, me.data (), me.size (), 0) < 0)
    {
      // The lock holds without the pid; the pid only makes the other run's message clearer.
    }

    try
    {
      // What is there now, and what of it a previous run wrote.
      std::vector<fs::path> present;
      for (auto it = fs::recursive_directory_iterator (dir, ec); !ec && it != fs::recursive_directory_iterator ();
           it.increment (ec))
      {
        const fs::path rel = it->path ().lexically_relative (dir);
        if (hidden (rel))
        {
          if (it->is_directory ())
            it.disable_recursion_pending ();
          continue;
        }
        if (!it->is_directory () || it->is_symlink ())
          present.push_back (rel);
      }
      if (ec)
        throw std::runtime_error (shown + ": cannot list it: " + ec.message ());
      std::sort (present.begin (), present.end ());
      if (!present.empty ())
      {
        if (!overwrite)
          throw std::runtime_error (shown + " already holds " + std::to_string (present.size ()) +
                                    (present.size () == 1 ? " file" : " files") + " (" + present.front ().string () +
                                    (present.size () > 1 ? ", ..." : "") +
                                    "): pass --overwrite to replace a previous run's output, or choose an empty folder");
        const std::vector<fs::path> previous = manifestFiles (dir);
        const std::set<fs::path> ours (previous.begin (), previous.end ());
        for (const auto &p : present)
          if (!ours.count (p))
            throw std::runtime_error (shown + " holds " + p.string () +
                                      ", which no arcfilter run wrote there: --overwrite replaces only a previous "
                                      "run's files; move it away, or choose an empty folder");
        std::set<fs::path> read;
        for (const auto &in : inputs)
          read.insert (OutputGuard::resolve (in));
        for (const auto &p : present)
          if (read.count (OutputGuard::resolve (dir / p)))
            throw std::runtime_error (shown + ": --overwrite would remove " + p.string () +
                                      ", an input of this run: write the outputs to another folder");
        std::set<fs::path> parents;
        for (const auto &p : present)
        {
          fs::remove (dir / p, ec);
          if (ec)
            throw std::runtime_error (shown + ": cannot remove the previous run's " + p.string () + ": " + ec.message ());
          for (fs::path q = p.parent_path (); !q.empty (); q = q.parent_path ())
            parents.insert (q);
        }
        // Deepest first; a folder that still holds something (a hidden file) stays.
        for (auto it = parents.rbegin (); it != parents.rend (); ++it)
          if (fs::is_empty (dir / *it, ec))
            fs::remove (dir / *it, ec);
      }
      // Before the first file: a run that dies now still leaves a manifest naming every file it
      // may have written, so the next --overwrite clears them all.
      writeManifest ("running", names_);
    }
    catch (...)
    {
      ::close (lock_fd_);
      lock_fd_ = -1;
      throw;
    }
  }

  OutputFolder::~OutputFolder ()
  {
    if (lock_fd_ >= 0)
    {
      // The pid is only for a concurrent run's message: two runs' folders are the same files.
      if (::ftruncate (lock_fd_, 0) != 0)
      {
      }
      ::close (lock_fd_);
    }
  }

  void
  OutputFolder::writeManifest (const std::string &status, const std::vector<fs::path> &files) const
  {
    nlohmann::json j;
    j["tool"] = tool_;
    j["status"] = status;
    nlohmann::json list = nlohmann::json::array ();
    for (const auto &f : files)
      list.push_back (f.generic_string ());
    j["files"] = std::move (list);
    // Invalid UTF-8 in a name is replaced in the manifest rather than throwing mid-run.
    writeTextFileAtomic ((dir_ / kManifestName).string (),
                         j.dump (2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n");
  }

  void
  OutputFolder::finish (const std::string &status)
  {
    std::vector<fs::path> written;
    std::error_code ec;
    for (const auto &n : names_)
      if (fs::exists (fs::symlink_status (dir_ / n, ec)))
        written.push_back (n);
    writeManifest (status, written);
  }
}
