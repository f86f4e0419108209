// Benchmarks of the flight simulator: one scan, and 1,000 scans written to disk.
#include <arcfilter/simulation/simulator.h>

#include <benchmark/benchmark.h>

#include <filesystem>
#include <string>
#include <thread>
#include <unistd.h>

namespace
{
  using arcfilter::simulation::SimulationConfig;
  using arcfilter::simulation::Simulator;

  SimulationConfig
  makeConfig (int env, int scans, int threads)
  {
    SimulationConfig c;
    c.environment = env;
    c.seed = 1;
    c.scans = scans;
    c.threads = threads;
    return c;
  }

  // One scan (28,800 rays + arcs), single thread; argument: environment. Scans taken in the arc phase.
  void
  BM_SimulateScan (benchmark::State &state)
  {
    const Simulator sim (makeConfig (static_cast<int> (state.range (0)), 0, 1));
    int index = 500;
    std::size_t points = 0;
    for (auto _ : state)
    {
      const auto scan = sim.simulateScan (index);
      points += scan.cloud.size ();
      benchmark::DoNotOptimize (scan.cloud.points.data ());
      index = index >= 700 ? 500 : index + 1;
    }
    state.counters["rays/s"] = benchmark::Counter (double (state.iterations ()) * sim.getSensor ().rays (),
                                                   benchmark::Counter::kIsRate);
    state.counters["points/scan"] = double (points) / double (state.iterations ());
  }
  BENCHMARK (BM_SimulateScan)->Arg (1)->Arg (2)->Arg (3)->Unit (benchmark::kMillisecond);

  // pcd_simulate's job: 1,000 scans of env 1 (take-off through the arc phase) written as binary PCDs
  // + manifest, with every hardware thread. Argument: threads (0 = hardware concurrency).
  void
  BM_Write1000Scans (benchmark::State &state)
  {
    const int threads = state.range (0) > 0 ? static_cast<int> (state.range (0))
                                            : static_cast<int> (std::max (1u, std::thread::hardware_concurrency ()));
    const std::filesystem::path dir =
        std::filesystem::temp_directory_path () / ("arcfilter_bench_simulate_" + std::to_string (::getpid ()));
    const Simulator sim (makeConfig (1, 1000, threads));
    for (auto _ : state)
    {
      std::string error;
      if (!sim.writeSequence (dir.string (), {}, error))
        state.SkipWithError (error.c_str ());
    }
    std::filesystem::remove_all (dir);
    state.counters["scans/s"] = benchmark::Counter (1000.0 * state.iterations (), benchmark::Counter::kIsRate);
    state.counters["threads"] = threads;
  }
  BENCHMARK (BM_Write1000Scans)->Arg (0)->Arg (1)->Unit (benchmark::kSecond)->Iterations (1)->UseRealTime ();
}

BENCHMARK_MAIN ();
