// pcd_filter: a PCD sequence in; filtered clouds, an OctoMap and the paper's timing table out.
#include <arcfilter/io/atomic_file.h>
#include <arcfilter/io/output_folder.h>
#include <arcfilter/io/output_guard.h>
#include <arcfilter/map/octomap_io.h>
#include <arcfilter/pipeline/pipeline.h>
#include <arcfilter/ros/ros_bag_source.h>
#include <arcfilter/ros/ros_bag_writer.h>
#include <arcfilter/version.h>

#include <algorithm>
#include <atomic>
#include <unistd.h>
#include <cerrno>
#include <cstring>
#include <map>
#include <memory>
#include <filesystem>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <spawn.h>
#include <sys/wait.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "bag_input.h"
#include "capture_input.h"
#include "cli.h"
#include "filter_options.h"
#include <pcl/console/print.h>

#include "progress.h"

#ifdef ARCFILTER_HAS_SNAPSHOT
extern char **environ;
#endif

namespace
{
  std::atomic<bool> g_stop{false};

  // What --config leaves out: where a run writes and how it looks, not what it computes.
  bool
  outputOption (const std::string &name)
  {
    for (const char *o : {"--config", "--output-dir", "--overwrite", "--map", "--map-every", "--metrics", "--timing-csv",
                          "--snapshot", "--quiet"})
      if (name == o)
        return true;
    return false;
  }

  /** The arguments that rerun the run \a path's metrics describe: its inputs, unless the command
    * line has some, and each option that shapes the result whose value differs from this
    * build's default, unless the command line gives it. Throws one line on a file that is not
    * pcd_filter metrics. */
  std::vector<std::string>
  configArguments (const std::string &path, const CLI::App &app, bool have_inputs, const std::string &cli_filter,
                   std::string &note)
  {
    std::ifstream in (path, std::ios::binary);
    if (!in)
      throw std::runtime_error ("--config " + path + ": cannot open: " + std::strerror (errno));
    nlohmann::json j;
    try
    {
      in >> j;
    }
    catch (const std::exception &)
    {
      throw std::runtime_error ("--config " + path + ": not JSON (a --metrics file of pcd_filter is expected)");
    }
    if (!j.is_object () || !j.contains ("options") || !j["options"].is_object () || !j.contains ("tool") ||
        !j["tool"].is_object () || j["tool"].value ("name", "") != "pcd_filter")
      throw std::runtime_error ("--config " + path + ": not the --metrics file of a pcd_filter run");
    const auto &options = j["options"];
    std::string filter = cli_filter;
    if (filter.empty ())
      filter = options.contains ("--filter") && options["--filter"].is_string () ? options["--filter"].get<std::string> () : "ratf";
    std::vector<std::string> args;
    for (const auto &[name, value] : options.items ())
    {
      const CLI::Option *o = nullptr;
      try
      {
        o = app.get_option (name);
      }
      catch (const CLI::OptionNotFound &)
      {
        throw std::runtime_error ("--config " + path + ": option " + name + " is unknown to this pcd_filter");
      }
      if (outputOption (name) || o->count () > 0 || !arcfilter_apps::actsOn (name, filter))
        continue;
      if (value.is_boolean ())
      {
        if (value.get<bool> ())
          args.push_back (name);
      }
      else if (value.is_array ())
      {
        for (const auto &v : value)  // "--name=v" each: a bare value list would swallow what follows
          args.push_back (name + "=" + (v.is_string () ? v.get<std::string> () : v.dump ()));
      }
      else if (value.is_string ())
      {
        const std::string v = value.get<std::string> ();
        if (v != o->get_default_str ())  // the default gives the same; and "-1" for auto is no valid input
          args.push_back (name + "=" + v);
      }
      else
        throw std::runtime_error ("--config " + path + ": option " + name + " has a value of the wrong kind");
    }
    if (!have_inputs)
    {
      if (!j.contains ("inputs") || !j["inputs"].is_object () || !j["inputs"].contains ("files") ||
          !j["inputs"]["files"].is_array () || j["inputs"]["files"].empty ())
        throw std::runtime_error ("--config " + path + ": lists no input files");
      // The scans read, one by one; a bag's are messages, named by the bag itself.
      const auto &inputs = j["inputs"];
      bool bag = false;
      if (inputs.contains ("arguments") && inputs["arguments"].is_array ())
        for (const auto &a : inputs["arguments"])
          bag = bag || (a.is_string () && (arcfilter::RosBagSource::isBag (a.get<std::string> ()) ||
                                           arcfilter::VelodynePcapSource::isCapture (a.get<std::string> ())));
      args.push_back ("--");
      for (const auto &f : bag ? inputs["arguments"] : inputs["files"])
        args.push_back (f.get<std::string> ());
    }
    const std::string version = j["tool"].value ("version", ""), git = j["tool"].value ("git", "");
    if (version != ARCFILTER_VERSION || git != ARCFILTER_GIT)
      note = "--config " + path + " was written by arcfilter " + version + " (" + git + "), this is " + ARCFILTER_VERSION +
             " (" + ARCFILTER_GIT + "): the options are the same, the results may differ";
    return args;
  }
  volatile std::sig_atomic_t g_signal = 0;

  void
  onSignal (int sig)
  {
    g_signal = sig;
    g_stop.store (true);
  }

#ifdef ARCFILTER_HAS_SNAPSHOT
  /** pcd_snapshot in this executable's directory, where the build tree and an install both put it.
    * --snapshot runs it rather than linking the renderer: VTK's libraries cost every run about
    * 40 ms of dynamic loading at start-up, with or without --snapshot. */
  std::string
  snapshotExecutable ()
  {
    std::error_code ec;
    const std::filesystem::path self = std::filesystem::read_symlink ("/proc/self/exe", ec);
    if (ec)
      throw std::runtime_error ("--snapshot: cannot find pcd_filter's directory (/proc/self/exe: " + ec.message () + ")");
    const std::filesystem::path exe = self.parent_path () / "pcd_snapshot";
    if (!std::filesystem::is_regular_file (exe, ec) || ::access (exe.c_str (), X_OK) != 0)
      throw std::runtime_error ("--snapshot needs pcd_snapshot beside pcd_filter: " + exe.string () +
                                " is missing or not executable");
    return exe.string ();
  }

  /** Run \a exe with \a args, no shell between (any byte in a path is safe), and wait for it. */
  void
  runTool (const std::string &exe, const std::vector<std::string> &args)
  {
    std::vector<char *> argv{const_cast<char *> (exe.c_str ())};
    for (const auto &a : args)
      argv.push_back (const_cast<char *> (a.c_str ()));
    argv.push_back (nullptr);
    std::fflush (nullptr);  // what we printed so far comes before what the tool prints
    pid_t pid = 0;
    const int err = ::posix_spawn (&pid, exe.c_str (), nullptr, nullptr, argv.data (), environ);
    if (err != 0)
      throw std::runtime_error (exe + ": cannot run: " + std::strerror (err));
    int status = 0;
    while (::waitpid (pid, &status, 0) < 0)
      if (errno != EINTR)
        throw std::runtime_error (exe + ": cannot wait for it: " + std::strerror (errno));
    if (WIFEXITED (status) && WEXITSTATUS (status) == 0)
      return;
    // Its own one-line error, if it printed one, is already on stderr.
    throw std::runtime_error ("--snapshot: pcd_snapshot " +
                              (WIFEXITED (status) ? "failed (exit status " + std::to_string (WEXITSTATUS (status)) + ")"
                                                  : "was killed by signal " + std::to_string (WTERMSIG (status))));
  }
#endif
}

int
main (int argc, char **argv)
{
  arcfilter::PipelineConfig cfg;
  std::vector<std::string> inputs;
  std::string poses_file, poses_format = "auto", frame = "sensor", metrics_path, snapshot_path, timing_csv;
  double scan_rate = 10.0;
  int threads = 1;
  bool quiet = false, overwrite = false;

  CLI::App app{"Filter transient arc noise out of a LiDAR PCD sequence and build an OctoMap.\n"
               "Reads the scans in order, judges each point with the chosen filter, writes the kept\n"
               "points (all fields unchanged) and a persistent OctoMap, and prints the per-stage\n"
               "timing table of the paper's Table IV.",
               "pcd_filter"};
  app.option_defaults ()->always_capture_default ();  // --help and the metrics show every default
  app.set_version_flag ("--version", std::string ("pcd_filter (arcfilter) ") + ARCFILTER_VERSION);
  app.add_option ("inputs", inputs,
                  "PCD directory (natural sort order), PCD files, or a list file (@FILE, .txt, .lst)");
  std::string config_path;
  app.add_option ("--config", config_path,
                  "Rerun the run a --metrics file describes: its inputs and every option that shapes the result; "
                  "outputs are named anew, and what this command line gives overrides it");
  auto &f = cfg.filter;
  arcfilter_apps::FilterOptionLists filter_lists;
  arcfilter_apps::addFilterOptions (app, cfg, filter_lists);
  app.add_flag ("--registered", f.registered, "Trust poses that never change (ratf, tprf): by default a sequence whose poses are all the same while its scenes move (identity poses from a moving vehicle) is found from its first scans, said in one line, and judged scan by scan; --registered keeps the memory, as for a sensor that did not move")
    ->excludes ("--independent-scans");
  std::string bag_topic, world_frame, output_bag, removed_topic, odom_topic;
  app.add_option ("--topic", bag_topic, "A .bag input: the PointCloud2 topic (default: the bag's only one)");
  app.add_option ("--world-frame", world_frame, "A .bag input: the tf frame poses are looked up in (default: the root of the tf tree above the clouds' frame)");
  app.add_option ("--odom-topic", odom_topic, "A .bag input: take the poses from this nav_msgs/Odometry topic (joined to the clouds' frame by /tf_static) instead of /tf");
  app.add_option ("--output-bag", output_bag, "A .bag input: a copy of it (every message, in time order) in which each cloud of --topic holds only its kept points");
  app.add_option ("--removed-topic", removed_topic, "With --output-bag: also write each cloud's removed points on this topic");
  arcfilter_apps::CaptureOptions capture_options;
  arcfilter_apps::addCaptureOptions (app, capture_options);
  app.add_option ("--frame", frame, "Frame of the points: sensor (transformed by the pose) or world")
    ->check (CLI::IsMember ({"sensor", "world"}))->capture_default_str ();
  app.add_option ("--poses", poses_file, "Pose file overriding VIEWPOINT: KITTI 3x4 or TUM 't tx ty tz qx qy qz qw', one pose per scan; for a .pcap input TUM poses interpolated at each rotation's sensor time");
  app.add_option ("--poses-format", poses_format, "Pose file format")->check (CLI::IsMember ({"auto", "kitti", "tum"}))->capture_default_str ();
  app.add_option ("--scan-rate", scan_rate, "Scan rate, Hz")->check (arcfilter_apps::Positive ())->capture_default_str ();
  app.add_option ("--output-dir", cfg.output_dir, "Write the filtered scans here, under the input names, same fields");
  app.add_flag ("--overwrite", overwrite, "Replace the files of a previous run in --output-dir (as its manifest names them); without it a folder that holds files is refused");
  app.add_option ("--map", cfg.map_path, "Write the OctoMap here (.bt compact binary, .ot full)");
  app.add_option ("--map-every", cfg.map_every, "Also write the map every N scans (0: only at the end)")->capture_default_str ();
  app.add_option ("--metrics", metrics_path, "Write counts and timings here as JSON");
  app.add_option ("--timing-csv", timing_csv, "Write one CSV row per scan: points, kept, resident memory (KiB) and the Table IV stage times (ms)");
#ifdef ARCFILTER_HAS_SNAPSHOT
  app.add_option ("--snapshot", snapshot_path,
                  "At the end, render the before/after of the run to this PNG (needs --output-dir or --map)");
#endif
  app.add_flag ("--skip-bad", cfg.skip_bad_files, "Skip unreadable or malformed files (counted) instead of stopping");
  app.add_option ("--threads", threads, "Threads: with 2, one filters and the other reads scans ahead, writes each scan's outputs and map update in order and prepares ratf's per-scan structures; with more, N - 1 read, one writes and N - 1 run the TPRF/ROR searches; results do not depend on it")->check (CLI::Range (1, 256))->capture_default_str ();
  app.add_flag ("-q,--quiet", quiet, "No progress bar and no summary");
  ARCFILTER_PARSE (app, argc, argv);
  std::string config_note;
  if (!config_path.empty ())
  {
    std::vector<std::string> args;
    try
    {
      args = configArguments (config_path, app, !inputs.empty (), app.count ("--filter") ? f.type : "", config_note);
    }
    catch (const std::exception &e)
    {
      return arcfilter_apps::usageError (app, e.what ());
    }
    // The config's arguments first: a "--" among the command line's must stay last.
    std::vector<std::string> all (args.begin (), std::find (args.begin (), args.end (), std::string ("--")));
    all.insert (all.end (), argv + 1, argv + argc);
    const auto dashes = std::find (args.begin (), args.end (), std::string ("--"));
    if (dashes != args.end ())
    {
      if (std::find (argv + 1, argv + argc, std::string ("--")) == argv + argc)
        all.push_back ("--");
      all.insert (all.end (), dashes + 1, args.end ());
    }
    app.clear ();
    const int rc = arcfilter_apps::parse (app, all);
    if (rc >= 0)
      return rc;
  }
  if (inputs.empty ())
    return arcfilter_apps::usageError (app, "inputs is required");
  if (!config_note.empty ())
    std::fprintf (stderr, "pcd_filter: warning: %s\n", arcfilter_apps::printable (config_note).c_str ());
  if (overwrite && cfg.output_dir.empty ())
    return arcfilter_apps::usageError (app, "--overwrite does nothing without --output-dir");
  {
    const std::string refused = arcfilter_apps::finishFilterOptions (app, cfg, filter_lists);
    if (!refused.empty ())
      return arcfilter_apps::usageError (app, refused);
    if (f.registered && f.type != "ratf" && f.type != "tprf")
      return arcfilter_apps::usageError (app, "--registered does nothing with --filter " + f.type + " (it is for ratf, tprf)");
    if (f.registered && f.buffer_scans <= 1)
      return arcfilter_apps::usageError (app, "--registered does nothing with --buffer-scans 1 (each scan is judged on its own)");
  }

  // PCL prints its own multi-line diagnostics; ours are one line each.
  pcl::console::setVerbosityLevel (pcl::console::L_ALWAYS);
  std::signal (SIGINT, onSignal);
  std::signal (SIGTERM, onSignal);
  std::signal (SIGXFSZ, SIG_IGN);  // a full disk / file-size limit becomes a write error, not a kill
  cfg.stop = &g_stop;

  const char *me = "pcd_filter";
  arcfilter::RunMetrics metrics;
  std::string snapshot_exe;
  arcfilter_apps::Progress bar (!quiet);
  int rc = 0;
  // The metrics say how the run ended, what it ran with (every option, defaults included) and
  // what it read, so that a failed run never reads as a shorter successful one. They are written
  // for every run that passed the output check, whatever ends it.
  std::vector<arcfilter::RunMetrics::Option> run_options;
  std::vector<arcfilter::Pose> all_poses;  // --poses, for a --snapshot of the scans not skipped
  std::vector<std::string> run_inputs;
  std::string input_summary;  // what a capture held
  bool started = false, failure_recorded = false;
  std::unique_ptr<arcfilter::OutputFolder> folder;  // locked from the output check to the end
  auto record = [&] (const std::string &status, const std::string &error) {
    metrics.status = status;
    metrics.error = error;
    metrics.tool = "pcd_filter";
    metrics.options = run_options;
    metrics.inputs = run_inputs;
    metrics.input_summary = input_summary;
    metrics.input_arguments.clear ();
    for (const auto &in : inputs)
      metrics.input_arguments.push_back (!in.empty () && in[0] == '@' ? "@" + std::filesystem::absolute (in.substr (1)).string ()
                                                                       : std::filesystem::absolute (in).string ());
    try
    {
      if (!metrics_path.empty ())
        arcfilter::writeTextFileAtomic (metrics_path, metrics.toJson ());
    }
    catch (...)
    {
      if (folder)
        folder->finish (status);
      throw;
    }
    if (folder)  // last: the metrics may be in the folder too
      folder->finish (status);
  };
  auto recordFailure = [&] (const std::string &error) {
    failure_recorded = true;
    try
    {
      record ("failed", error);
    }
    catch (const std::exception &w)  // the run's own error is the one to report
    {
      std::fprintf (stderr, "%s: warning: %s\n", me, arcfilter_apps::printable (w.what ()).c_str ());
    }
  };
  try
  {
    if (!snapshot_path.empty () && cfg.output_dir.empty () && cfg.map_path.empty ())
      throw std::runtime_error ("--snapshot needs --output-dir or --map to show the result");
#ifdef ARCFILTER_HAS_SNAPSHOT
    if (!snapshot_path.empty ())
      snapshot_exe = snapshotExecutable ();
#endif
    // A ROS bag is one input of its own; anything else is PCD files, folders or lists.
    bool bag_input = false;
    for (const auto &in : inputs)
      bag_input = bag_input || arcfilter::RosBagSource::isBag (in);
    if (bag_input && inputs.size () > 1)
      throw std::runtime_error ("a .bag input is read alone: filter each bag, or the PCD files, in a run of its own");
    if (!bag_input && !bag_topic.empty ())
      throw std::runtime_error ("--topic is for a .bag input");
    if (!bag_input && !world_frame.empty ())
      throw std::runtime_error ("--world-frame is for a .bag input");
    if (!bag_input && !odom_topic.empty ())
      throw std::runtime_error ("--odom-topic is for a .bag input");
    if (bag_input && frame == "world" && !odom_topic.empty ())
      throw std::runtime_error ("--odom-topic does nothing with --frame world: no pose is looked up");
    if (!bag_input && !output_bag.empty ())
      throw std::runtime_error ("--output-bag is for a .bag input");
    if (!removed_topic.empty () && output_bag.empty ())
      throw std::runtime_error ("--removed-topic needs --output-bag");
    if (bag_input && frame == "world" && !world_frame.empty ())
      throw std::runtime_error ("--world-frame does nothing with --frame world: no transform is looked up");
    // So is a Velodyne capture: its rotations are the scans, its sensor's clock their stamps.
    bool capture_input = false;
    for (const auto &in : inputs)
      capture_input = capture_input || arcfilter::VelodynePcapSource::isCapture (in);
    if (capture_input && inputs.size () > 1)
      throw std::runtime_error ("a .pcap input is read alone: filter each capture in a run of its own");
    if (const std::string o = arcfilter_apps::captureOptionGiven (app); !capture_input && !o.empty ())
      throw std::runtime_error (o + " is for a .pcap input");
    if (capture_input && frame == "world")
      throw std::runtime_error ("--frame world does not fit a .pcap input: its points are in the sensor's frame");
    if (capture_input && poses_format == "kitti")
      throw std::runtime_error ("--poses-format kitti does not fit a .pcap input: its poses are matched by time (TUM)");
    if (capture_input && app.count ("--scan-rate") > 0)
      throw std::runtime_error ("--scan-rate does nothing with a .pcap input: its scans are its rotations, stamped by the sensor");
    std::shared_ptr<arcfilter::VelodynePcapSource> capture_source;
    std::shared_ptr<arcfilter::RosBagSource> bag_source;
#ifdef ARCFILTER_HAS_ROS
    std::unique_ptr<arcfilter::RosBagWriter> bag_writer;
#endif
    auto openInputs = [&] () {
      if (capture_input)
      {
        capture_source = arcfilter_apps::openCapture (inputs.front (), capture_options, poses_file);
        return arcfilter::SequenceReader (capture_source, scan_rate);
      }
      if (!bag_input)
        return arcfilter::SequenceReader (arcfilter::SequenceReader::listInputs (inputs), scan_rate);
      bag_source = arcfilter_apps::openBag (inputs.front (), {bag_topic, world_frame, frame == "world", odom_topic});
      return arcfilter::SequenceReader (bag_source, scan_rate);
    };
    arcfilter::SequenceReader reader = openInputs ();
    // Before hours of work, and before anything is written: no output may destroy an input or
    // another output, and each must be writable where it is named.
    {
      arcfilter::OutputGuard guard;
      guard.addInputs (reader.files ());
      for (const auto &in : inputs)  // list files and pose files are inputs too
        guard.addInputArgument (in);
      if (!poses_file.empty ())
        guard.addInput (poses_file);
      if (!capture_options.calibration.empty ())
        guard.addInput (capture_options.calibration);
      if (!config_path.empty ())
        guard.addInput (config_path);
      if (!cfg.output_dir.empty ())
        guard.addOutputDir (cfg.output_dir, "--output-dir", reader.files ());
      if (!cfg.map_path.empty ())
      {
        guard.addOutputFile (cfg.map_path, "--map", {".bt", ".ot"});
        guard.addOutputFile (arcfilter::mapOriginPath (cfg.map_path), "--map's origin");
      }
      if (!metrics_path.empty ())
        guard.addOutputFile (metrics_path, "--metrics", {".json"});
      if (!timing_csv.empty ())
        guard.addOutputFile (timing_csv, "--timing-csv", {".csv"});
      if (!snapshot_path.empty ())
        guard.addOutputFile (snapshot_path, "--snapshot", {".png"});
      if (!output_bag.empty ())
        guard.addOutputFile (output_bag, "--output-bag", {".bag"});
      guard.check ();
      guard.makeFolders ();
    }
    for (const CLI::Option *o : app.get_options ())
    {
      const std::string name = o->get_name ();
      if (name.rfind ("--", 0) != 0 || name == "--help" || name == "--version")
        continue;
      arcfilter::RunMetrics::Option opt;
      opt.name = name;
      if (o->get_expected_max () == 0)
      {
        opt.kind = arcfilter::RunMetrics::Option::Kind::Flag;
        opt.set = o->count () > 0 &&
                  (o->results ().empty () || (o->results ().back () != "false" && o->results ().back () != "0"));
      }
      else
      {
        if (o->get_expected_max () > 1)
          opt.kind = arcfilter::RunMetrics::Option::Kind::List;
        if (o->count () > 0)
          opt.values = o->results ();
        else if (opt.kind == arcfilter::RunMetrics::Option::Kind::Value)
          opt.values = {o->get_default_str ()};
        // A pose or calibration file named relative to where the run started is named absolute, for --config.
        if ((name == "--poses" || name == "--calibration") && !opt.values.empty () && !opt.values.front ().empty ())
          opt.values = {std::filesystem::absolute (opt.values.front ()).string ()};
      }
      run_options.push_back (std::move (opt));
    }
    for (const auto &f : reader.files ())
      run_inputs.push_back (std::filesystem::absolute (f).string ());
    started = true;
    if (capture_source)
    {
      input_summary = capture_source->describe ();
      if (!capture_source->summary ().damage.empty ())
        std::fprintf (stderr, "%s: warning: %s\n", me, arcfilter_apps::printable (input_summary).c_str ());
    }
    if (!poses_file.empty () && !capture_source)
    {
      const auto fmt = poses_format == "kitti" ? arcfilter::PoseFormat::Kitti
                     : poses_format == "tum" ? arcfilter::PoseFormat::Tum : arcfilter::PoseFormat::Auto;
      auto poses = arcfilter::readPoseFile (poses_file, fmt);
      if (poses.size () != reader.size ())
        throw std::runtime_error (poses_file + ": " + std::to_string (poses.size ()) + " poses for " +
                                  std::to_string (reader.size ()) + " scans");
      all_poses = poses;
      reader.setPoses (std::move (poses));
    }
    if (!cfg.output_dir.empty ())
    {
      // This run's files in the folder: the scans, and any other output named inside it.
      std::vector<std::filesystem::path> names;
      for (const auto &f : reader.files ())
        names.push_back (f.filename ());
      const std::filesystem::path dir = arcfilter::OutputGuard::resolve (cfg.output_dir);
      const std::string origin_path = cfg.map_path.empty () ? "" : arcfilter::mapOriginPath (cfg.map_path);
      for (const std::string *other : std::initializer_list<const std::string *>{&cfg.map_path, &origin_path, &metrics_path, &timing_csv, &snapshot_path, &output_bag})
        if (!other->empty ())
        {
          const std::filesystem::path rel = arcfilter::OutputGuard::resolve (*other).lexically_relative (dir);
          if (!rel.empty () && *rel.begin () != "..")
            names.push_back (rel);
        }
      std::vector<std::filesystem::path> read = reader.files ();
      if (!poses_file.empty ())
        read.push_back (poses_file);
      try
      {
        folder = std::make_unique<arcfilter::OutputFolder> (cfg.output_dir, "--output-dir", "pcd_filter", overwrite,
                                                            names, read);
      }
      catch (...)
      {
        failure_recorded = true;  // a refused folder gets nothing written, metrics included
        throw;
      }
    }
    cfg.world_frame = frame == "world";
#ifdef ARCFILTER_HAS_ROS
    if (!output_bag.empty ())
    {
      bag_writer = std::make_unique<arcfilter::RosBagWriter> (inputs.front (), bag_source->topic (), output_bag, removed_topic);
      cfg.on_kept = [&bag_writer] (const arcfilter::Scan &scan, const pcl::Indices &kept) { bag_writer->write (scan.index, kept); };
    }
#endif
    cfg.filter.scan_rate = scan_rate;
    cfg.filter.threads = static_cast<unsigned> (threads);
    std::unique_ptr<std::FILE, int (*) (std::FILE *)> csv (nullptr, &std::fclose);
    if (!timing_csv.empty ())
    {
      csv.reset (std::fopen (timing_csv.c_str (), "w"));
      if (!csv)
        throw std::runtime_error (timing_csv + ": cannot create file: " + std::strerror (errno));
      std::fprintf (csv.get (), "scan,file,points,kept,rss_kb");
      for (std::size_t i = 0; i < static_cast<std::size_t> (arcfilter::Stage::Count); ++i)
        std::fprintf (csv.get (), ",%s_ms", arcfilter::StageTimer::key (static_cast<arcfilter::Stage> (i)));
      std::fprintf (csv.get (), "\n");
    }
    std::vector<std::string> filtered_files;  // for --snapshot: the scans filtered, not those skipped
    auto report = [&] (std::size_t index, const std::string &path, std::size_t points, long long kept, const double *ms) {
      if (!snapshot_path.empty ())
        filtered_files.push_back (path);
      if (!csv)
        return;
      const std::string file = std::filesystem::path (path).filename ().string ();
      // Resident set size now (not the peak), so memory can be followed along a long run.
      long rss_pages = 0, size_pages = 0;
      if (std::FILE *statm = std::fopen ("/proc/self/statm", "r"))
      {
        if (std::fscanf (statm, "%ld %ld", &size_pages, &rss_pages) != 2)
          rss_pages = 0;
        std::fclose (statm);
      }
      // The file name quoted (RFC 4180): names may hold commas and quotes.
      std::string quoted = "\"";
      for (const char ch : file)
        quoted += ch == '"' ? std::string ("\"\"") : std::string (1, ch);
      quoted += '"';
      std::fprintf (csv.get (), "%zu,%s,%zu,%lld,%ld", index, quoted.c_str (), points, kept,
                    rss_pages * (::sysconf (_SC_PAGESIZE) / 1024));
      for (std::size_t i = 0; i < static_cast<std::size_t> (arcfilter::Stage::Count); ++i)
        std::fprintf (csv.get (), ",%.4f", ms[i]);
      std::fprintf (csv.get (), "\n");
    };
    try
    {
      arcfilter::runPipeline (cfg, reader, metrics,
                              [&] (std::size_t d, std::size_t t) { bar.update (d, t); },
                              [&] (const std::string &w) { bar.interrupt (); std::fprintf (stderr, "%s: warning: %s\n", me, arcfilter_apps::printable (w).c_str ()); },
                              report);
      if (csv && (std::fflush (csv.get ()) != 0 || std::ferror (csv.get ())))
        throw std::runtime_error (timing_csv + ": cannot write (disk full?)");
#ifdef ARCFILTER_HAS_ROS
      if (bag_writer)
        bag_writer->finish (!metrics.interrupted);
#endif
    }
    catch (...)
    {
      bar.interrupt ();
      throw;
    }
    if (metrics.scans == 0 && metrics.scans_skipped > 0)
      throw std::runtime_error ("every input was skipped as bad (" + std::to_string (metrics.scans_skipped) +
                                (metrics.scans_skipped == 1 ? " file" : " files") + "): nothing was filtered");
    record (metrics.interrupted ? "interrupted" : "ok", "");
#ifdef ARCFILTER_HAS_SNAPSHOT
    if (!snapshot_path.empty () && !metrics.interrupted)
    {
      // With --skip-bad the before panel draws the scans filtered, not the files skipped: a list
      // of them (absolute: a list's relative paths are the list's) and, with --poses, their poses.
      struct TempFile
      {
        std::string path;
        ~TempFile () { if (!path.empty ()) ::unlink (path.c_str ()); }
        void
        write (const std::string &text, const char *what)
        {
          char name[] = "/tmp/arcfilter-snapshot-XXXXXX";
          const int fd = ::mkstemp (name);
          if (fd < 0)
            throw std::runtime_error (std::string ("--snapshot: cannot create a ") + what + " in /tmp: " + std::strerror (errno));
          path = name;
          const bool ok = ::write (fd, text.data (), text.size ()) == static_cast<ssize_t> (text.size ());
          ::close (fd);
          if (!ok)
            throw std::runtime_error (std::string ("--snapshot: cannot write the ") + what + " to " + path);
        }
      } list, pose_list;
      if (metrics.scans_skipped > 0 && !capture_source)  // a capture's rotations are not files to list
      {
        std::map<std::string, std::size_t> position;
        for (std::size_t i = 0; i < reader.files ().size (); ++i)
          position[reader.files ()[i].string ()] = i;
        std::string text, pose_text;
        char line[512];
        for (const auto &f : filtered_files)
        {
          text += std::filesystem::absolute (f).string () + "\n";
          if (all_poses.empty ())
            continue;
          const std::size_t i = position.at (f);
          const auto &p = all_poses[i];
          std::snprintf (line, sizeof line, "%zu %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", i, p.t.x (), p.t.y (),
                         p.t.z (), p.q.x (), p.q.y (), p.q.z (), p.q.w ());
          pose_text += line;
        }
        list.write (text, "list file");
        if (!all_poses.empty ())
          pose_list.write (pose_text, "pose file");
      }
      // "--opt=value" and "--" keep values and inputs that start with '-' from being read as options.
      std::vector<std::string> args{"-q", "--frame=" + frame, "--before-label=raw",
                                    "--after-label=filtered (" + cfg.filter.type + ")",
                                    "--title=pcd_filter --filter " + cfg.filter.type,
                                    "--output=" + snapshot_path,
                                    "--after=" + (cfg.output_dir.empty () ? cfg.map_path : cfg.output_dir)};
      if (!pose_list.path.empty ())
      {
        args.push_back ("--poses=" + pose_list.path);
        args.push_back ("--poses-format=tum");
      }
      else if (!poses_file.empty ())
      {
        args.push_back ("--poses=" + poses_file);
        args.push_back ("--poses-format=" + (capture_source ? std::string ("tum") : poses_format));
      }
      if (capture_source)
        for (const auto &a : arcfilter_apps::captureArguments (capture_options))
          args.push_back (a);
      args.push_back ("--");
      if (!list.path.empty ())
        args.push_back ("@" + list.path);
      else
        args.insert (args.end (), inputs.begin (), inputs.end ());
      runTool (snapshot_exe, args);
      if (folder)  // the picture may be in the folder too
        folder->finish (metrics.interrupted ? "interrupted" : "ok");
    }
#endif
  }
  catch (const std::exception &e)
  {
    bar.interrupt ();
    if (started && !failure_recorded)
      recordFailure (arcfilter_apps::printable (e.what ()));
    std::fprintf (stderr, "%s: error: %s\n", me, arcfilter_apps::printable (e.what ()).c_str ());
    return 1;
  }

  bar.interrupt ();
  if (metrics.interrupted)
  {
    std::fprintf (stderr, "%s: interrupted after %llu scans; map and metrics cover those scans\n", me,
                  static_cast<unsigned long long> (metrics.scans));
    rc = 128 + static_cast<int> (g_signal);
  }
  if (!quiet)
  {
    if (!input_summary.empty ())
      std::printf ("input: %s\n", arcfilter_apps::printable (input_summary).c_str ());
    std::printf ("%s", metrics.timer.table ().c_str ());
    std::printf ("scans %llu (skipped %llu, empty %llu), points in %llu, kept %llu, removed %llu "
                 "(non-finite %llu), occupied voxels %llu, points out of map range %llu\n",
                 (unsigned long long) metrics.scans, (unsigned long long) metrics.scans_skipped,
                 (unsigned long long) metrics.empty_scans, (unsigned long long) metrics.points_in,
                 (unsigned long long) metrics.points_kept, (unsigned long long) metrics.points_removed,
                 (unsigned long long) metrics.points_non_finite, (unsigned long long) metrics.occupied_voxels,
                 (unsigned long long) metrics.points_out_of_map_range);
    if (!metrics.geometry_use.empty ())
    {
      // What the filter assumed of the sensor, and where it came from.
      const auto &g = metrics.geometry;
      const std::string from = metrics.geometry_scan < metrics.inputs.size ()
                                 ? std::filesystem::path (metrics.inputs[metrics.geometry_scan]).filename ().string () : "";
      std::printf ("sensor: azimuth step %g deg", metrics.filter.azimuth_resolution_deg);
      if (metrics.filter.type == "ratf" && metrics.filter.ratf_ring_support)
        std::printf (", ring spacing %g deg", metrics.filter.elevation_step_deg);
      if (g.measured && g.pattern == "rings" && g.tilt_deg >= 0.5)
        std::printf (", spin axis (%.3f, %.3f, %.3f)", g.spin_axis.x (), g.spin_axis.y (), g.spin_axis.z ());
      std::printf (" (%s, from %s)", metrics.geometry_use.c_str (), from.c_str ());
      if (g.measured)
        std::printf ("; its returns reach %.0f m (99 %%)", g.range_p99_m);
      std::printf ("\n");
      for (const auto &e : metrics.geometry_epochs)
      {
        const std::string at = e.scan < metrics.inputs.size () ? std::filesystem::path (metrics.inputs[e.scan]).filename ().string () : "";
        std::printf ("sensor: from %s on, azimuth step %g deg", at.c_str (), e.azimuth_resolution_deg);
        if (metrics.filter.type == "ratf" && e.rings)
          std::printf (", ring spacing %g deg", e.ring_spacing_deg);
        std::printf (" (measured again: the sampling changed)\n");
      }
    }
    if (!cfg.output_dir.empty ())
      std::printf ("filtered scans: %s\n", cfg.output_dir.c_str ());
    if (!cfg.map_path.empty ())
    {
      std::printf ("map: %s", cfg.map_path.c_str ());
      if (metrics.origin[0] != 0.0 || metrics.origin[1] != 0.0 || metrics.origin[2] != 0.0)
        std::printf (" (in the local frame world - (%.17g, %.17g, %.17g), as %s says)", metrics.origin[0],
                     metrics.origin[1], metrics.origin[2], arcfilter::mapOriginPath (cfg.map_path).c_str ());
      std::printf ("\n");
    }
    if (!output_bag.empty ())
      std::printf ("filtered bag: %s\n", output_bag.c_str ());
    if (!metrics_path.empty ())
      std::printf ("metrics: %s\n", metrics_path.c_str ());
    if (!snapshot_path.empty () && !metrics.interrupted)
      std::printf ("snapshot: %s\n", snapshot_path.c_str ());
  }
  return rc;
}
