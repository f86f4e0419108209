#include <arcfilter/impl/file_name.hpp>
#include <arcfilter/io/output_guard.h>

#include <algorithm>
#include <cctype>
#include <map>
#include <set>
#include <stdexcept>
#include <sys/stat.h>
#include <unistd.h>

namespace fs = std::filesystem;

namespace arcfilter
{
  namespace
  {
    using Identity = std::pair<dev_t, ino_t>;

    bool
    identity (const fs::path &p, Identity &id)
    {
      struct stat st;
      if (::stat (p.c_str (), &st) != 0)
        return false;
      id = {st.st_dev, st.st_ino};
      return true;
    }

    // The nearest folder of p's that exists must be a folder the run may write into (outputs'
    // missing parents are created).
    void
    checkWritableParent (const fs::path &resolved, const fs::path &shown, const std::string &what)
    {
      std::error_code ec;
      fs::path dir = resolved.parent_path ();
      while (!dir.empty () && !fs::exists (dir, ec))
        dir = dir.parent_path ();
      if (dir.empty ())
        dir = ".";
      if (!fs::is_directory (dir, ec))
        throw std::runtime_error (shown.string () + " (" + what + "): " + dir.string () + " is a file, not a folder");
      if (::access (dir.c_str (), W_OK) != 0)
        throw std::runtime_error (shown.string () + " (" + what + "): folder " + dir.string () + " is not writable");
    }
  }

  fs::path
  OutputGuard::resolve (const fs::path &p)
  {
    std::error_code ec;
    const fs::path abs = fs::absolute (p, ec);
    fs::path r = fs::weakly_canonical (ec ? p : abs, ec);
    if (ec)
      r = abs.lexically_normal ();
    if (r.filename ().empty () && r.has_parent_path ())  // "out/": no trailing separator
      r = r.parent_path ();
    return r;
  }

  void
  OutputGuard::addInput (const fs::path &file)
  {
    inputs_.push_back (file);
    resolved_inputs_.push_back (resolve (file));
  }

  void
  OutputGuard::addInputs (const std::vector<fs::path> &files)
  {
    for (const auto &f : files)
      addInput (f);
  }

  void
  OutputGuard::addInputArgument (const std::string &arg)
  {
    const fs::path file = !arg.empty () && arg[0] == '@' ? fs::path (arg.substr (1)) : fs::path (arg);
    std::error_code ec;
    if (!arg.empty () && fs::is_regular_file (file, ec))
      addInput (file);
  }

  void
  OutputGuard::makeFolders () const
  {
    for (const auto &f : files_)
    {
      const fs::path parent = f.path.parent_path ();
      std::error_code ec;
      if (!parent.empty ())
        fs::create_directories (parent, ec);
      if (ec)
        throw std::runtime_error (f.path.string () + " (" + f.what + "): cannot create its folder: " + ec.message ());
    }
  }

  void
  OutputGuard::addOutputFile (const fs::path &file, const std::string &what, const std::vector<std::string> &extensions)
  {
    files_.push_back ({file, resolve (file), what, extensions});
  }

  void
  OutputGuard::addOutputDir (const fs::path &dir, const std::string &what, const std::vector<fs::path> &names)
  {
    dirs_.push_back ({dir, resolve (dir), what, names});
  }

  void
  OutputGuard::check () const
  {
    std::error_code ec;
    std::map<Identity, std::size_t> input_ids;
    std::map<fs::path, std::size_t> input_paths;
    for (std::size_t i = 0; i < inputs_.size (); ++i)
    {
      Identity id;
      if (identity (resolved_inputs_[i], id))
        input_ids.emplace (id, i);
      input_paths.emplace (resolved_inputs_[i], i);
    }
    // Which input, if any, the file at p is.
    auto inputAt = [&] (const fs::path &resolved) -> const fs::path * {
      const auto it = input_paths.find (resolved);
      if (it != input_paths.end ())
        return &inputs_[it->second];
      Identity id;
      if (identity (resolved, id))
      {
        const auto jt = input_ids.find (id);
        if (jt != input_ids.end ())
          return &inputs_[jt->second];
      }
      return nullptr;
    };

    // Every file the run writes, to find two outputs on one file.
    std::map<fs::path, std::string> written;
    auto claim = [&] (const fs::path &resolved, const std::string &shown) {
      const auto [it, fresh] = written.emplace (resolved, shown);
      if (!fresh)
        throw std::runtime_error (it->second + " and " + shown + " are the same file");
    };

    for (const auto &d : dirs_)
    {
      if (fs::exists (d.resolved, ec) && !fs::is_directory (d.resolved, ec))
        throw std::runtime_error (d.path.string () + " (" + d.what + "): is a file, not a folder");
      // An input directly in it: its files are written under their inputs' names, and a folder
      // of raw scans would fill with filtered ones of the same names. (An input deeper down is
      // never a target: each target is checked below.)
      for (std::size_t i = 0; i < inputs_.size (); ++i)
        if (resolved_inputs_[i].parent_path () == d.resolved)
          throw std::runtime_error (d.path.string () + " (" + d.what + ") holds the input " + inputs_[i].string () +
                                    ": write the outputs to another folder");
      checkWritableParent (d.resolved / "x", d.path, d.what);
      std::map<fs::path, std::size_t> names;
      for (std::size_t i = 0; i < d.names.size (); ++i)
      {
        const fs::path name = d.names[i].filename ();
        const auto [it, fresh] = names.emplace (name, i);
        if (!fresh)
          throw std::runtime_error ("two inputs are named " + name.string () + " (" + d.names[it->second].string () +
                                    ", " + d.names[i].string () + ") and " + d.what +
                                    " would keep only one: filter them in separate runs");
        const fs::path target = d.resolved / name;
        if (const fs::path *in = inputAt (target))
          throw std::runtime_error ((d.path / name).string () + " (" + d.what + ") is the input " + in->string ());
        claim (target, (d.path / name).string () + " (" + d.what + ")");
      }
    }
    for (const auto &f : files_)
    {
      const std::string shown = f.path.string () + " (" + f.what + ")";
      if (f.path.empty () || f.path.filename ().empty ())
        throw std::runtime_error (f.what + ": '" + f.path.string () + "' names no file");
      // Data first: what would be destroyed, then what is merely misnamed.
      if (const fs::path *in = inputAt (f.resolved))
        throw std::runtime_error (shown + " is the input " + in->string () + ": choose another path");
      for (const auto &d : dirs_)
        for (const auto &n : d.names)
          if (f.resolved == d.resolved / n.filename ())
            throw std::runtime_error (shown + " is also written by " + d.what + " (from " + n.string () + ")");
      claim (f.resolved, shown);
      if (fs::is_directory (f.resolved, ec))
        throw std::runtime_error (shown + ": is a folder, not a file");
      if (!f.extensions.empty ())
      {
        const std::string ext = detail::lowerExtension (f.path);
        if (std::find (f.extensions.begin (), f.extensions.end (), ext) == f.extensions.end ())
        {
          std::string list;
          for (const auto &x : f.extensions)
            list += (list.empty () ? "" : " or ") + x;
          throw std::runtime_error (shown + ": must end in " + list);
        }
      }
      checkWritableParent (f.resolved, f.path, f.what);
    }
  }
}
