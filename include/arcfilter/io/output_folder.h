#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace arcfilter
{
  /** \brief A folder that one run writes into: locked against concurrent runs, and holding, when
    * the run ends, exactly the files of that run.
    *
    * A folder that already holds files is refused, so that a second run never leaves the first
    * run's scans beside its own. With \a overwrite the files of the previous run are removed
    * first; they are known from the manifest every run leaves in the folder
    * (".arcfilter-manifest.json": the tool, how the run ended, the files it wrote). Files that no
    * run wrote there are never removed: such a folder is refused even with \a overwrite. Hidden
    * files (".name") are not files of a run and are left alone, as readers skip them.
    *
    * The lock is an advisory flock() on ".arcfilter.lock", held until the object is destroyed, so
    * a run that dies leaves no stale lock. Every error is a std::runtime_error of one line.
    */
  class OutputFolder
  {
    public:
      static constexpr const char *kManifestName = ".arcfilter-manifest.json";
      static constexpr const char *kLockName = ".arcfilter.lock";

      /** \brief Creates \a dir when missing, locks it and clears the previous run's files.
        * \param[in] what the option that named it, for messages ("--output-dir")
        * \param[in] tool the tool writing, for the manifest
        * \param[in] names the files this run may write, relative to \a dir
        * \param[in] inputs files the run reads: never removed, even when a manifest names them
        */
      OutputFolder (const std::filesystem::path &dir, const std::string &what, const std::string &tool,
                    bool overwrite, const std::vector<std::filesystem::path> &names,
                    const std::vector<std::filesystem::path> &inputs = {});
      ~OutputFolder ();
      OutputFolder (const OutputFolder &) = delete;
      OutputFolder &operator= (const OutputFolder &) = delete;

      /** \brief Rewrites the manifest with how the run ended ("ok", "interrupted", "failed") and
        * the files of the run that exist now. */
      void finish (const std::string &status);

      /** \brief The files a manifest in \a dir names (relative to it); empty when there is none.
        * \throws std::runtime_error when it cannot be read. */
      static std::vector<std::filesystem::path> manifestFiles (const std::filesystem::path &dir);

      const std::filesystem::path &path () const { return dir_; }

    private:
      void writeManifest (const std::string &status, const std::vector<std::filesystem::path> &files) const;

      std::filesystem::path dir_;
      std::string tool_;
      std::vector<std::filesystem::path> names_;
      int lock_fd_ = -1;
  };
}
