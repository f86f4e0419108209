#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace arcfilter
{
  /** \brief The check every tool makes before its first scan, so that no run destroys a user's
    * data: an output is never an input, an output folder never holds an input, two outputs are
    * never one file, and every output can be written where it is named.
    *
    * Paths are compared after resolving symbolic links (and ".."), and files that exist are also
    * compared by identity, so a hard link or another spelling of an input is caught too.
    * check() throws std::runtime_error with one line that names both paths; it writes nothing.
    */
  class OutputGuard
  {
    public:
      /** \brief A file the run reads. */
      void addInput (const std::filesystem::path &file);
      void addInputs (const std::vector<std::filesystem::path> &files);
      /** \brief The file a command-line input names, when it is one: a scan, a map, a list file
        * (also as "@LIST"). A folder names no file: add the scans it lists. */
      void addInputArgument (const std::string &arg);

      /** \brief A file the run writes; \a what names it in messages ("--map"). When \a extensions
        * is not empty the file must end in one of them (compared without case, with the dot). */
      void addOutputFile (const std::filesystem::path &file, const std::string &what,
                          const std::vector<std::string> &extensions = {});

      /** \brief A folder the run writes \a names into (file names, relative to it). */
      void addOutputDir (const std::filesystem::path &dir, const std::string &what,
                         const std::vector<std::filesystem::path> &names);

      /** \brief Throws on the first problem found; creates and writes nothing. */
      void check () const;
      /** \brief After check(): make the missing folders of every output file, as a writer makes
        * its output folder. \throws std::runtime_error naming the output. */
      void makeFolders () const;

      /** \brief \a p with symbolic links and ".." resolved as far as it exists. */
      static std::filesystem::path resolve (const std::filesystem::path &p);

    private:
      struct Output
      {
        std::filesystem::path path, resolved;
        std::string what;
        std::vector<std::string> extensions;
      };
      struct OutputDir
      {
        std::filesystem::path path, resolved;
        std::string what;
        std::vector<std::filesystem::path> names;
      };
      std::vector<std::filesystem::path> inputs_, resolved_inputs_;
      std::vector<Output> files_;
      std::vector<OutputDir> dirs_;
  };
}
