#pragma once

#include <array>
#include <cstddef>
#include <string>

namespace arcfilter
{
  /** \brief The per-scan stages of the paper's Table IV. */
  enum class Stage : std::size_t
  {
    BufferConstruction = 0,  ///< building the neighbour search over the transient buffer
    BufferUpdate,            ///< adding the scan to the buffer, dropping the oldest
    NeighbourSearch,         ///< radius / K-th neighbour searches and decisions
    GlobalMapUpdate,         ///< OctoMap node updates
    TotalMapUpdate,          ///< voxelization + global map update
    TotalIteration,          ///< everything above for one scan (file I/O excluded)
    Count
  };

  /** \brief Mean and max per scan of each Table IV stage, in ms.
    *
    * Times are added to the current scan with add(); endScan() closes it. A stage that does not
    * run in a scan (the map is updated every M scans) counts as 0 ms in that scan's mean, as in
    * the paper's per-cycle averages. A stage never used by the filter (the buffer rows of ROR and
    * LIOR) is reported "N/A".
    */
  class StageTimer
  {
    public:
      /** \brief Add \a ms to \a stage in the current scan. */
      void add (Stage stage, double ms);
      /** \brief The current (not yet closed) scan's times, ms, indexed by Stage. */
      const double *current () const { return current_.data (); }
      /** \brief Close the current scan. */
      void endScan ();
      /** \brief Mark a stage as not applicable (reported N/A). */
      void setApplicable (Stage stage, bool applicable);
      /** \brief True unless marked not applicable. */
      bool applicable (Stage stage) const { return applicable_[idx (stage)]; }
      /** \brief Mean ms per scan. */
      double mean (Stage stage) const;
      /** \brief Max ms in one scan. */
      double max (Stage stage) const { return max_[idx (stage)]; }
      /** \brief Scans closed. */
      std::size_t scans () const { return scans_; }
      /** \brief The paper's row title of a stage. */
      static const char *name (Stage stage);
      /** \brief A snake_case key for a stage, for JSON. */
      static const char *key (Stage stage);
      /** \brief The timing table, one row per stage: title, mean ms, max ms. */
      std::string table () const;

    private:
      static std::size_t idx (Stage s) { return static_cast<std::size_t> (s); }
      static constexpr std::size_t N = static_cast<std::size_t> (Stage::Count);
      std::array<double, N> current_{};
      std::array<double, N> sum_{};
      std::array<double, N> max_{};
      std::array<bool, N> applicable_{true, true, true, true, true, true};
      std::size_t scans_ = 0;
  };
}
