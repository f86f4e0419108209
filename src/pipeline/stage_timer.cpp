#include <arcfilter/pipeline/stage_timer.h>

#include <algorithm>
#include <cstdio>
#include <sstream>

namespace arcfilter
{
  void StageTimer::add (Stage stage, double ms) { current_[idx (stage)] += ms; }

  void
  StageTimer::endScan ()
  {
    for (std::size_t i = 0; i < N; ++i)
    {
      sum_[i] += current_[i];
      max_[i] = std::max (max_[i], current_[i]);
      current_[i] = 0.0;
    }
    ++scans_;
  }

  void StageTimer::setApplicable (Stage stage, bool applicable) { applicable_[idx (stage)] = applicable; }

  double StageTimer::mean (Stage stage) const { return scans_ ? sum_[idx (stage)] / scans_ : 0.0; }

  const char *
  StageTimer::name (Stage stage)
  {
    static const char *names[] = {"Transient Buffer Construction", "Transient Buffer Update",
                                  "Radius Neighbor Search", "Global Map Update", "Total Map Update",
                                  "Total Iteration"};
    return names[idx (stage)];
  }

  const char *
  StageTimer::key (Stage stage)
  {
    static const char *keys[] = {"transient_buffer_construction", "transient_buffer_update",
                                 "radius_neighbor_search", "global_map_update", "total_map_update",
                                 "total_iteration"};
    return keys[idx (stage)];
  }

  std::string
  StageTimer::table () const
  {
    std::ostringstream o;
    char line[160];
    std::snprintf (line, sizeof line, "%-31s %12s %12s\n", "Stage (per scan)", "mean (ms)", "max (ms)");
    o << line;
    for (std::size_t i = 0; i < N; ++i)
    {
      const auto s = static_cast<Stage> (i);
      if (applicable (s))
        std::snprintf (line, sizeof line, "%-31s %12.3f %12.3f\n", name (s), mean (s), max (s));
      else
        std::snprintf (line, sizeof line, "%-31s %12s %12s\n", name (s), "N/A", "N/A");
      o << line;
    }
    return o.str ();
  }
}
