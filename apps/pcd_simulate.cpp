// pcd_simulate: a labelled VLP-16 power-line flight. All the work is in arcfilter::simulation.
#include <arcfilter/io/output_folder.h>
#include <arcfilter/simulation/simulator.h>

#include <CLI/CLI.hpp>

#include "cli.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <thread>
#include <unistd.h>

int
main (int argc, char **argv)
{
  using arcfilter::simulation::SimulationConfig;
  using arcfilter::simulation::Simulator;

  SimulationConfig config;
  config.threads = static_cast<int> (std::max (1u, std::thread::hardware_concurrency ()));
  std::string output_dir;
  int scans = 0;
  double duration = 0.0;
  bool no_arcs = false, quiet = false, overwrite = false;

  CLI::App app{"Simulate a LiDAR power-line inspection flight (by default the paper's VLP-16, mounted on its\n"
               "side) with electric-arc noise and per-point ground truth. Writes one binary PCD per scan (fields x y z intensity\n"
               "label; label 1 = arc, 0 = real structure; points in the sensor frame; VIEWPOINT = sensor pose\n"
               "in the world frame) named 000000.pcd, ... and manifest.json (parameters, seed, per-scan counts).\n"
               "The same options and seed give byte-identical files, whatever --threads.",
               "pcd_simulate"};
  app.add_option ("--env", config.environment, "Environment of the paper's Table III (1, 2 or 3)")
      ->check (CLI::Range (1, 3))
      ->capture_default_str ();
  app.add_option ("--seed", config.seed, "Seed of the sensor noise, wind and arcs (the site geometry is fixed per env)")
      ->capture_default_str ();
  auto *o_scans = app.add_option ("--scans", scans, "Number of scans at 10 Hz (default: Table III: 1160, 1060, 1180)")
                      ->check (arcfilter_apps::Positive ());
  auto *o_dur = app.add_option ("--duration", duration, "Flight duration in seconds (alternative to --scans)")
                    ->check (arcfilter_apps::Positive ());
  o_scans->excludes (o_dur);
  o_dur->excludes (o_scans);
  app.add_option ("--speed", config.speed, "Cruise speed in m/s (the paper flies 0.5-1; accepted 0.1-3)")
      ->check (arcfilter_apps::Within (0.1, 3.0))
      ->capture_default_str ();
  app.add_option ("--arc-rate", config.arc_rate,
                  "Arc particles per second while the drone is near an energized conductor (default 0.6)")
      ->check (arcfilter_apps::NonNegative ());
  app.add_option ("--sensor", config.sensor,
                  "LiDAR: vlp16, vlp32 (VLP-32C), hdl64 (HDL-64E S2), os1-64, os1-128 (Ouster OS1), mid360 (Livox "
                  "Mid-360, a non-repetitive band), avia (Livox Avia, a non-repetitive rosette)")
      ->check (CLI::IsMember (arcfilter::simulation::LidarModel::names ()))
      ->capture_default_str ();
  app.add_option ("--mount", config.mount,
                  "How the sensor sits on the drone: side (spin axis along the drone's lateral axis, the paper's), "
                  "upright (spin axis up), inverted (upside down), down (a forward-looking scanner looking down); "
                  "default: side for vlp16, inverted for mid360, down for avia, upright for the others")
      ->check (CLI::IsMember ({"side", "upright", "inverted", "down"}));
  app.add_flag ("--no-arcs", no_arcs,
                "Noise-free twin flight: same seed gives the same real returns, arc points absent and the real "
                "returns they occluded restored (the paper's ground-truth method)");
  app.add_option ("-o,--output-dir", output_dir, "Output directory (created if missing; a folder that holds files is refused)")->required ();
  app.add_flag ("--overwrite", overwrite, "Replace the files of a previous run in --output-dir (as its manifest names them)");
  app.add_option ("--threads", config.threads, "Worker threads (output does not depend on it)")
      ->check (CLI::Range (1, 256))
      ->capture_default_str ();
  app.add_flag ("-q,--quiet", quiet, "Print nothing on success");

  ARCFILTER_PARSE (app, argc, argv);

  config.arcs = !no_arcs;
  if (duration > 0.0)
    config.scans = std::max (1, static_cast<int> (std::lround (duration / Simulator::kScanPeriod)));
  else
    config.scans = scans;

  try
  {
    const Simulator sim (config);
    std::vector<std::filesystem::path> names;
    char name[32];
    for (int i = 0; i < sim.scanCount (); ++i)
    {
      std::snprintf (name, sizeof (name), "%06d.pcd", i);
      names.emplace_back (name);
    }
    names.emplace_back ("manifest.json");
    arcfilter::OutputFolder folder (output_dir, "--output-dir", "pcd_simulate", overwrite, names);
    const bool tty = !quiet && isatty (fileno (stderr));
    std::string error;
    auto progress = [tty] (int done, int total) {
      if (tty && (done % 10 == 0 || done == total))
      {
        std::fprintf (stderr, "\rpcd_simulate: scan %d/%d", done, total);
        if (done == total)
          std::fprintf (stderr, "\n");
        std::fflush (stderr);
      }
    };
    if (!sim.writeSequence (output_dir, progress, error))
    {
      if (tty)
        std::fprintf (stderr, "\n");
      std::cerr << "pcd_simulate: error: " << arcfilter_apps::printable (error) << "\n";
      folder.finish ("failed");
      return 1;
    }
    folder.finish ("ok");
    if (!quiet)
      std::cout << "pcd_simulate: env " << config.environment << ", seed " << config.seed << ": wrote "
                << sim.scanCount () << " scans and manifest.json to " << output_dir << "\n";
  }
  catch (const std::exception &e)
  {
    std::cerr << "pcd_simulate: error: " << arcfilter_apps::printable (e.what ()) << "\n";
    return 1;
  }
  return 0;
}
