// End-to-end tests of the pcd_filter binary on generated sequences and on ../shared/data/kitti00.
#include <arcfilter/point_types.h>
#include <arcfilter/io/pcd_sequence_writer.h>
#include <arcfilter/io/sequence_reader.h>
#include <arcfilter/map/octomap_io.h>

#include <cmath>
#include <csignal>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>
#include <cstdlib>
#include <filesystem>
#include <algorithm>
#include <fstream>
#include <map>
#include <numeric>
#include <random>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>
#include <octomap/OcTree.h>
#include <pcl/io/pcd_io.h>

#include "cli_utils.h"
#include "test_utils.h"

namespace fs = std::filesystem;
using Cloud = pcl::PointCloud<arcfilter::PointXYZIL>;
using arcfilter_test::countLines;
using arcfilter_test::Fixture;
using arcfilter_test::loadJson;

namespace
{
  /** World-frame truth of the generated sequence. */
  struct Truth
  {
    std::vector<Eigen::Vector3f> structure;         // persistent points (world)
    std::vector<std::vector<Eigen::Vector3f> > arcs; // per scan (world)
  };

  /** A sensor moving along x past a ground plane and a wall; 25 one-scan arc particles a scan,
    * spread over 30 x 10 x 16 m (nearest-neighbour distance about 3 m, as the paper measured). */
  Truth
  writeSequence (const fs::path &dir, int scans, std::uint32_t seed = 5)
  {
    fs::create_directories (dir);
    std::mt19937 rng (seed);
    std::normal_distribution<float> noise (0.f, 0.02f);
    std::uniform_real_distribution<float> u (-1.f, 1.f), inten (0.f, 60.f);
    Truth t;
    for (float x = 0.f; x < 30.f; x += 0.4f)
      for (float y = -8.f; y < 8.f; y += 0.4f)
        t.structure.emplace_back (x, y, 0.f);
    for (float x = 0.f; x < 30.f; x += 0.4f)
      for (float z = 0.f; z < 6.f; z += 0.4f)
        t.structure.emplace_back (x, 8.f, z);
    for (int s = 0; s < scans; ++s)
    {
      Eigen::Isometry3f pose = Eigen::Isometry3f::Identity ();
      pose.translation () = Eigen::Vector3f (5.f + 0.5f * s, 0.f, 3.f);
      pose.linear () = Eigen::AngleAxisf (0.05f * s, Eigen::Vector3f::UnitZ ()).toRotationMatrix ();
      Cloud c;
      for (const auto &w : t.structure)
      {
        const Eigen::Vector3f p = pose.inverse () * (w + Eigen::Vector3f (noise (rng), noise (rng), noise (rng)));
        c.push_back ({p.x (), p.y (), p.z (), inten (rng), arcfilter::LABEL_REAL});
      }
      t.arcs.emplace_back ();
      for (int i = 0; i < 25; ++i)
      {
        const Eigen::Vector3f w (15.f + 15.f * u (rng), 5.f * u (rng), 14.f + 8.f * u (rng));
        t.arcs.back ().push_back (w);
        const Eigen::Vector3f p = pose.inverse () * w;
        c.push_back ({p.x (), p.y (), p.z (), inten (rng), arcfilter::LABEL_ARC});
      }
      c.sensor_origin_ << pose.translation (), 0.f;
      c.sensor_orientation_ = Eigen::Quaternionf (pose.linear ());
      char name[32];
      std::snprintf (name, sizeof name, "scan%d.pcd", s);
      pcl::io::savePCDFileBinary ((dir / name).string (), c);
    }
    return t;
  }

  octomap::OcTree *
  loadMap (const fs::path &p)
  {
    auto *t = new octomap::OcTree (0.1);
    if (!t->readBinary (p.string ()))
    {
      delete t;
      return nullptr;
    }
    return t;
  }

  double
  occupiedShare (const octomap::OcTree &t, const std::vector<Eigen::Vector3f> &pts)
  {
    std::set<octomap::OcTreeKey, bool (*) (const octomap::OcTreeKey &, const octomap::OcTreeKey &)> keys (
      [] (const octomap::OcTreeKey &a, const octomap::OcTreeKey &b) {
        return std::tie (a[0], a[1], a[2]) < std::tie (b[0], b[1], b[2]);
      });
    for (const auto &p : pts)
      keys.insert (t.coordToKey (p.x (), p.y (), p.z ()));
    std::size_t occ = 0;
    for (const auto &k : keys)
    {
      const auto *n = t.search (k);
      occ += (n && t.isNodeOccupied (n)) ? 1 : 0;
    }
    return keys.empty () ? 0.0 : static_cast<double> (occ) / keys.size ();
  }

}

TEST (PcdFilter, EndToEndKeepsStructureDropsArcs)
{
  Fixture fx;
  const auto truth = writeSequence (fx.dir / "in", 8);
  // The paper's filter: these synthetic planes are not sampled like a lidar's rings, which the
  // default (ratf) needs for its range-aware support.
  const auto r = fx.run ((fx.dir / "in").string () + " --filter tprf --output-dir " + (fx.dir / "out").string () +
                         " --map " + (fx.dir / "map.bt").string () + " --metrics " + (fx.dir / "m.json").string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  EXPECT_EQ (r.err, "");
  EXPECT_NE (r.out.find ("Radius Neighbor Search"), std::string::npos);

  // Filtered scans: loadable, labels and intensities carried through, arcs mostly gone.
  std::size_t arcs_in = 0, arcs_out = 0, real_in = 0, real_out = 0;
  for (int s = 0; s < 8; ++s)
  {
    const std::string name = "scan" + std::to_string (s) + ".pcd";
    Cloud in, out;
    ASSERT_EQ (pcl::io::loadPCDFile ((fx.dir / "in" / name).string (), in), 0);
    ASSERT_EQ (pcl::io::loadPCDFile ((fx.dir / "out" / name).string (), out), 0) << name;
    EXPECT_TRUE (out.sensor_origin_.isApprox (in.sensor_origin_));
    std::map<std::tuple<float, float, float>, std::pair<float, std::uint32_t> > by_xyz;
    for (const auto &p : in)
    {
      by_xyz[{p.x, p.y, p.z}] = {p.intensity, p.label};
      (p.label == arcfilter::LABEL_ARC ? arcs_in : real_in)++;
    }
    for (const auto &p : out)
    {
      const auto it = by_xyz.find ({p.x, p.y, p.z});
      ASSERT_NE (it, by_xyz.end ());
      EXPECT_EQ (it->second.first, p.intensity);
      EXPECT_EQ (it->second.second, p.label);
      (p.label == arcfilter::LABEL_ARC ? arcs_out : real_out)++;
    }
  }
  EXPECT_LE (arcs_out, arcs_in / 20) << arcs_out << " of " << arcs_in;
  EXPECT_GE (real_out, real_in * 95 / 100);

  // The map: persistent structure present, transient particles absent.
  std::unique_ptr<octomap::OcTree> map (loadMap (fx.dir / "map.bt"));
  ASSERT_TRUE (map);
  EXPECT_GE (occupiedShare (*map, truth.structure), 0.95);
  std::vector<Eigen::Vector3f> all_arcs;
  for (const auto &a : truth.arcs)
    all_arcs.insert (all_arcs.end (), a.begin (), a.end ());
  EXPECT_LE (occupiedShare (*map, all_arcs), 0.05);

  // Metrics agree with the files.
  const auto m = loadJson (fx.dir / "m.json");
  EXPECT_EQ (m["scans"], 8);
  EXPECT_EQ (m["points_in"].get<std::size_t> (), arcs_in + real_in);
  EXPECT_EQ (m["points_kept"].get<std::size_t> (), arcs_out + real_out);
  EXPECT_GT (m["occupied_voxels"].get<std::size_t> (), 100u);
  for (const char *k : {"transient_buffer_construction", "transient_buffer_update", "radius_neighbor_search",
                        "global_map_update", "total_map_update", "total_iteration"})
  {
    ASSERT_TRUE (m["timing_ms"].contains (k)) << k;
    EXPECT_GE (m["timing_ms"][k]["max"].get<double> (), m["timing_ms"][k]["mean"].get<double> ());
  }

  // pcd_evaluate agrees with the counts made here, at point level, and scores the map too.
  {
    const std::string cmd = std::string (PCD_EVALUATE_EXE) + " --raw " + (fx.dir / "in").string () + " --filtered " +
                            (fx.dir / "out").string () + " --map " + (fx.dir / "map.bt").string () + " --json >" +
                            (fx.dir / "eval.json").string () + " 2>" + (fx.dir / "eval.err").string ();
    const int rc = std::system (cmd.c_str ());
    std::ifstream ef (fx.dir / "eval.err");
    const std::string eval_err ((std::istreambuf_iterator<char> (ef)), std::istreambuf_iterator<char> ());
    ASSERT_EQ (rc, 0) << eval_err;
    EXPECT_EQ (eval_err, "");
    const auto e = loadJson (fx.dir / "eval.json");
    for (const char *level : {"voxel", "point", "voxel_map"})
      for (const char *k : {"tp", "fn", "fp", "tn", "accuracy", "precision", "recall", "f1"})
        EXPECT_TRUE (e[level].contains (k)) << level << " " << k;
    EXPECT_EQ (e["point"]["tp"].get<std::size_t> (), arcs_in - arcs_out);
    EXPECT_EQ (e["point"]["fn"].get<std::size_t> (), arcs_out);
    EXPECT_EQ (e["point"]["fp"].get<std::size_t> (), real_in - real_out);
    EXPECT_EQ (e["point"]["tn"].get<std::size_t> (), real_out);
    EXPECT_GT (e["voxel"]["f1"].get<double> (), 80.0);
    EXPECT_GT (e["voxel_map"]["recall"].get<double> (), 90.0);
  }

  // pcd_evaluate --errors never replaces a scan it scores, raw or filtered, nor the map.
  for (const fs::path &victim : {fx.dir / "in" / "scan0.pcd", fx.dir / "out" / "scan0.pcd", fx.dir / "map.bt"})
  {
    const auto before = fs::file_size (victim);
    const auto stamp = fs::last_write_time (victim);
    const std::string cmd = std::string (PCD_EVALUATE_EXE) + " --raw " + (fx.dir / "in").string () + " --filtered " +
                            (fx.dir / "out").string () + " --map " + (fx.dir / "map.bt").string () + " --errors " +
                            victim.string () + " >/dev/null 2>" + (fx.dir / "eval.err").string ();
    const int status = std::system (cmd.c_str ());
    std::ifstream ef (fx.dir / "eval.err");
    const std::string err ((std::istreambuf_iterator<char> (ef)), std::istreambuf_iterator<char> ());
    EXPECT_EQ (WEXITSTATUS (status), 1) << victim;
    EXPECT_NE (err.find ("(--errors) is the input"), std::string::npos) << err;
    EXPECT_EQ (countLines (err), 1u) << err;
    EXPECT_EQ (fs::file_size (victim), before) << victim;
    EXPECT_EQ (fs::last_write_time (victim), stamp) << victim;
  }

  // ROR is the weaker baseline but still runs end to end; LIOR reads intensity.
  EXPECT_EQ (fx.run ((fx.dir / "in").string () + " --filter ror -q").rc, 0);
  EXPECT_EQ (fx.run ((fx.dir / "in").string () + " --filter lior -q").rc, 0);
  const auto b = fx.run ((fx.dir / "in").string () + " --filter tprf --batch --map " + (fx.dir / "batch.ot").string () + " -q");
  EXPECT_EQ (b.rc, 0) << b.err;
  EXPECT_TRUE (fs::exists (fx.dir / "batch.ot"));
}

TEST (PcdFilter, BadInputsGiveOneClearLine)
{
  Fixture fx;
  writeSequence (fx.dir / "in", 4);

  auto r = fx.run ((fx.dir / "nothere").string ());
  EXPECT_EQ (r.rc, 1);
  EXPECT_EQ (countLines (r.err), 1u) << r.err;
  EXPECT_NE (r.err.find ((fx.dir / "nothere").string () + ": no such file"), std::string::npos) << r.err;

  fs::create_directories (fx.dir / "empty");
  r = fx.run ((fx.dir / "empty").string ());
  EXPECT_EQ (r.rc, 1);
  EXPECT_NE (r.err.find ("directory has no .pcd files"), std::string::npos) << r.err;

  // LIOR on xyz-only data.
  Cloud c;
  c.push_back ({1.f, 2.f, 3.f, 0.f, 0u});
  pcl::PointCloud<pcl::PointXYZ> xyz;
  xyz.push_back ({1.f, 2.f, 3.f});
  fs::create_directories (fx.dir / "xyz");
  pcl::io::savePCDFileBinary ((fx.dir / "xyz" / "a.pcd").string (), xyz);
  r = fx.run ((fx.dir / "xyz").string () + " --filter lior");
  EXPECT_EQ (r.rc, 1);
  EXPECT_EQ (countLines (r.err), 1u) << r.err;
  EXPECT_NE (r.err.find ("a.pcd: the lior filter needs an 'intensity' field"), std::string::npos) << r.err;
  EXPECT_EQ (fx.run ((fx.dir / "xyz").string () + " -q").rc, 0);  // TPRF needs xyz only

  // Output directory blocked by a file.
  { std::ofstream f (fx.dir / "blocker"); f << "x"; }
  r = fx.run ((fx.dir / "in").string () + " --output-dir " + (fx.dir / "blocker").string ());
  EXPECT_EQ (r.rc, 1);
  EXPECT_NE (r.err.find ("blocker (--output-dir): is a file, not a folder"), std::string::npos) << r.err;

  // Pose count mismatch.
  { std::ofstream f (fx.dir / "poses.txt"); f << "1 0 0 0 0 1 0 0 0 0 1 0\n"; }
  r = fx.run ((fx.dir / "in").string () + " --poses " + (fx.dir / "poses.txt").string ());
  EXPECT_EQ (r.rc, 1);
  EXPECT_NE (r.err.find ("1 poses for 4 scans"), std::string::npos) << r.err;

  // A truncated file in the middle: the run stops there, naming it, and what was done stays valid.
  {
    std::ifstream in (fx.dir / "in" / "scan2.pcd", std::ios::binary);
    std::string bytes ((std::istreambuf_iterator<char> (in)), std::istreambuf_iterator<char> ());
    std::ofstream out (fx.dir / "in" / "scan2.pcd", std::ios::binary | std::ios::trunc);
    out << bytes.substr (0, bytes.size () / 2);
  }
  r = fx.run ((fx.dir / "in").string () + " --filter tprf --map " + (fx.dir / "m.bt").string () + " --metrics " +
              (fx.dir / "m.json").string () + " --output-dir " + (fx.dir / "out").string ());
  EXPECT_EQ (r.rc, 1);
  EXPECT_EQ (countLines (r.err), 1u) << r.err;
  EXPECT_NE (r.err.find ("scan2.pcd: truncated binary data"), std::string::npos) << r.err;
  std::unique_ptr<octomap::OcTree> map (loadMap (fx.dir / "m.bt"));
  ASSERT_TRUE (map);
  EXPECT_GT (map->size (), 0u);
  EXPECT_EQ (loadJson (fx.dir / "m.json")["scans"], 2);
  Cloud back;
  EXPECT_EQ (pcl::io::loadPCDFile ((fx.dir / "out" / "scan1.pcd").string (), back), 0);
  EXPECT_FALSE (fs::exists (fx.dir / "out" / "scan2.pcd"));

  // --skip-bad goes on past it and counts it.
  r = fx.run ((fx.dir / "in").string () + " --skip-bad --metrics " + (fx.dir / "m2.json").string ());
  EXPECT_EQ (r.rc, 0) << r.err;
  EXPECT_NE (r.err.find ("scan2.pcd: truncated binary data"), std::string::npos) << r.err;
  const auto m = loadJson (fx.dir / "m2.json");
  EXPECT_EQ (m["scans"], 3);
  EXPECT_EQ (m["scans_skipped"], 1);
}

TEST (PcdFilter, CommandLineErrorsExit2InOneReadableLine)
{
  Fixture fx;
  writeSequence (fx.dir / "in", 2);
  const std::string in = (fx.dir / "in").string ();
  struct Case { std::string args, message; };
  const std::vector<Case> cases = {
    {" --radius -1", "pcd_filter: error: --radius: must be > 0 (got -1) (see --help)\n"},
    {" --radius nan", "pcd_filter: error: --radius: NaN and Inf are not allowed (got 'nan') (see --help)\n"},
    // An option without a range of its own refuses NaN and Inf too.
    {" --max-range inf", "pcd_filter: error: --max-range: NaN and Inf are not allowed (got 'inf') (see --help)\n"},
    {" --p-floor 2", "pcd_filter: error: --p-floor: must be in [0, 1] (got 2) (see --help)\n"},
    {" --no-such-option", "pcd_filter: error: The following argument was not expected: --no-such-option (see --help)\n"},
    {" --ratf-with free-space --ratf-without free-space",
     "pcd_filter: error: --ratf-with: free-space is also in --ratf-without (see --help)\n"},
    // Every option acts on the chosen filter or is refused.
    {" --radius 0.5", "pcd_filter: error: --radius does nothing with --filter ratf (it is for tprf, ror, lior) (see --help)\n"},
    {" --filter tprf --ring-spacing 1", "pcd_filter: error: --ring-spacing does nothing with --filter tprf (it is for ratf) (see --help)\n"},
    {" --filter none --k 3", "pcd_filter: error: --k does nothing with --filter none (it is for tprf, ror, lior) (see --help)\n"},
  };
  for (const auto &c : cases)
  {
    const auto r = fx.run (in + c.args + " --output-dir " + (fx.dir / "out").string ());
    EXPECT_EQ (r.rc, 2) << c.args;
    EXPECT_EQ (r.err, c.message) << c.args;
    EXPECT_FALSE (fs::exists (fx.dir / "out")) << c.args << ": nothing is written";
  }
  EXPECT_EQ (fx.run ("--help").rc, 0);
  EXPECT_EQ (fx.run ("--version").rc, 0);
}

TEST (PcdFilter, SkipBadWithEveryFileBadFailsAndReportsNoTimes)
{
  Fixture fx;
  fs::create_directories (fx.dir / "in");
  for (const char *n : {"a.pcd", "b.pcd"})
    std::ofstream (fx.dir / "in" / n) << "not a point cloud\n";
  const auto r = fx.run ((fx.dir / "in").string () + " --skip-bad -q --metrics " + (fx.dir / "m.json").string ());
  EXPECT_EQ (r.rc, 1) << r.err;
  EXPECT_NE (r.err.find ("pcd_filter: error: every input was skipped as bad (2 files): nothing was filtered"),
             std::string::npos) << r.err;
  const auto m = loadJson (fx.dir / "m.json");
  EXPECT_EQ (m["scans"].get<int> (), 0);
  EXPECT_EQ (m["scans_skipped"].get<int> (), 2);
  // No scan, no time: null, not a mean of 0 ms.
  for (const auto &kv : m["timing_ms"].items ())
    EXPECT_TRUE (kv.value ().is_null ()) << kv.key ();
}

namespace
{
  std::vector<std::string>
  filesUnder (const fs::path &dir)
  {
    std::vector<std::string> names;
    for (const auto &e : fs::recursive_directory_iterator (dir))
      if (!e.is_directory ())
        names.push_back (e.path ().lexically_relative (dir).generic_string ());
    std::sort (names.begin (), names.end ());
    return names;
  }
}

TEST (PcdFilter, UsedOutputFolderIsRefusedOrReplacedWhole)
{
  Fixture fx;
  writeSequence (fx.dir / "six", 6);
  writeSequence (fx.dir / "three", 3, 9);
  const std::string out = (fx.dir / "out").string ();
  auto r = fx.run ((fx.dir / "six").string () + " -q --output-dir " + out + " --metrics " + out + "/m.json");
  ASSERT_EQ (r.rc, 0) << r.err;
  const std::vector<std::string> six = {".arcfilter-manifest.json", ".arcfilter.lock", "m.json", "scan0.pcd", "scan1.pcd",
                                        "scan2.pcd", "scan3.pcd", "scan4.pcd", "scan5.pcd"};
  EXPECT_EQ (filesUnder (out), six);
  auto manifest = loadJson (fs::path (out) / ".arcfilter-manifest.json");
  EXPECT_EQ (manifest["status"], "ok");
  EXPECT_EQ (manifest["tool"], "pcd_filter");
  EXPECT_EQ (manifest["files"].size (), 7u);

  // A second run into it is refused, and changes nothing.
  r = fx.run ((fx.dir / "three").string () + " -q --output-dir " + out);
  EXPECT_EQ (r.rc, 1);
  EXPECT_NE (r.err.find ("already holds 7 files"), std::string::npos) << r.err;
  EXPECT_NE (r.err.find ("--overwrite"), std::string::npos) << r.err;
  EXPECT_EQ (countLines (r.err), 1u) << r.err;
  EXPECT_EQ (filesUnder (out), six);

  // --overwrite replaces the whole previous run: nothing stale is left beside the new scans.
  r = fx.run ((fx.dir / "three").string () + " -q --overwrite --output-dir " + out);
  ASSERT_EQ (r.rc, 0) << r.err;
  EXPECT_EQ (filesUnder (out), (std::vector<std::string>{".arcfilter-manifest.json", ".arcfilter.lock", "scan0.pcd",
                                                         "scan1.pcd", "scan2.pcd"}));
  manifest = loadJson (fs::path (out) / ".arcfilter-manifest.json");
  EXPECT_EQ (manifest["files"], (nlohmann::json{"scan0.pcd", "scan1.pcd", "scan2.pcd"}));

  // A file no run wrote there is never removed, even with --overwrite; hidden files are no one's.
  std::ofstream (fs::path (out) / ".DS_Store") << "x";
  std::ofstream (fs::path (out) / "notes.txt") << "field notes";
  r = fx.run ((fx.dir / "six").string () + " -q --overwrite --output-dir " + out);
  EXPECT_EQ (r.rc, 1);
  EXPECT_NE (r.err.find ("holds notes.txt, which no arcfilter run wrote there"), std::string::npos) << r.err;
  EXPECT_TRUE (fs::exists (fs::path (out) / "notes.txt"));
  EXPECT_TRUE (fs::exists (fs::path (out) / "scan2.pcd"));
  fs::remove (fs::path (out) / "notes.txt");
  r = fx.run ((fx.dir / "six").string () + " -q --overwrite --output-dir " + out);
  EXPECT_EQ (r.rc, 0) << r.err;
  EXPECT_TRUE (fs::exists (fs::path (out) / ".DS_Store"));

  // Only hidden files: an empty folder.
  fs::create_directories (fx.dir / "hidden_only");
  std::ofstream (fx.dir / "hidden_only" / ".keep") << "";
  r = fx.run ((fx.dir / "three").string () + " -q --output-dir " + (fx.dir / "hidden_only").string ());
  EXPECT_EQ (r.rc, 0) << r.err;

  // --overwrite means nothing without --output-dir.
  r = fx.run ((fx.dir / "three").string () + " -q --overwrite --map " + (fx.dir / "m.bt").string ());
  EXPECT_EQ (r.rc, 2);
  EXPECT_NE (r.err.find ("--overwrite does nothing without --output-dir"), std::string::npos) << r.err;
}

TEST (PcdFilter, ConcurrentRunsIntoOneFolderAreRefused)
{
  Fixture fx;
  writeSequence (fx.dir / "in", 3);
  const fs::path out = fx.dir / "out";
  fs::create_directories (out);
  // Another run holding the folder: its lock, taken as pcd_filter takes it.
  const int fd = ::open ((out / ".arcfilter.lock").c_str (), O_RDWR | O_CREAT, 0644);
  ASSERT_GE (fd, 0);
  ASSERT_EQ (::flock (fd, LOCK_EX | LOCK_NB), 0);
  ASSERT_EQ (::write (fd, "4242\n", 5), 5);
  auto r = fx.run ((fx.dir / "in").string () + " -q --output-dir " + out.string ());
  EXPECT_EQ (r.rc, 1);
  EXPECT_NE (r.err.find ("another run is writing into it (pid 4242)"), std::string::npos) << r.err;
  EXPECT_EQ (countLines (r.err), 1u) << r.err;
  EXPECT_FALSE (fs::exists (out / "scan0.pcd"));
  ::close (fd);  // a run that ends (or dies) releases it
  r = fx.run ((fx.dir / "in").string () + " -q --output-dir " + out.string ());
  EXPECT_EQ (r.rc, 0) << r.err;
  EXPECT_TRUE (fs::exists (out / "scan0.pcd"));
}

TEST (PcdSimulate, UsedOutputFolderIsRefusedOrReplacedWhole)
{
  Fixture fx;
  const std::string out = (fx.dir / "sim").string ();
  auto r = fx.runExe (PCD_SIMULATE_EXE, "--scans 6 -q -o " + out);
  ASSERT_EQ (r.rc, 0) << r.err;
  EXPECT_EQ (filesUnder (out).size (), 9u);  // 6 scans, manifest.json, the folder's manifest and lock
  r = fx.runExe (PCD_SIMULATE_EXE, "--scans 3 -q -o " + out);
  EXPECT_EQ (r.rc, 1);
  EXPECT_NE (r.err.find ("already holds 7 files"), std::string::npos) << r.err;
  r = fx.runExe (PCD_SIMULATE_EXE, "--scans 3 -q --overwrite -o " + out);
  ASSERT_EQ (r.rc, 0) << r.err;
  EXPECT_EQ (filesUnder (out), (std::vector<std::string>{".arcfilter-manifest.json", ".arcfilter.lock", "000000.pcd",
                                                         "000001.pcd", "000002.pcd", "manifest.json"}));
  EXPECT_EQ (loadJson (fs::path (out) / "manifest.json")["scans"].size (), 3u);
}

namespace
{
  std::string
  slurp (const fs::path &p)
  {
    std::ifstream f (p, std::ios::binary);
    return std::string ((std::istreambuf_iterator<char> (f)), std::istreambuf_iterator<char> ());
  }

  std::string
  viewpointLine (const std::string &pcd)
  {
    const auto at = pcd.find ("\nVIEWPOINT ");
    return at == std::string::npos ? "" : pcd.substr (at + 1, pcd.find ('\n', at + 1) - at - 1);
  }

  std::string
  withoutViewpoint (std::string pcd)
  {
    const std::string line = viewpointLine (pcd);
    return line.empty () ? pcd : pcd.erase (pcd.find (line), line.size ());
  }

  /** An ASCII PCD of \a c (world frame) moved by \a shift; x y z as FLOAT64 when \a dbl. */
  void
  writeWorldPcd (const fs::path &file, const Cloud &c, const Eigen::Vector3d &shift, bool dbl, const arcfilter::Pose &pose)
  {
    std::ofstream f (file);
    char line[256];
    f << "VERSION 0.7\nFIELDS x y z intensity label\nSIZE " << (dbl ? "8 8 8" : "4 4 4") << " 4 4\nTYPE F F F F U\n"
      << "COUNT 1 1 1 1 1\nWIDTH " << c.size () << "\nHEIGHT 1\n";
    std::snprintf (line, sizeof line, "VIEWPOINT %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", pose.t.x () + shift.x (),
                   pose.t.y () + shift.y (), pose.t.z () + shift.z (), pose.q.w (), pose.q.x (), pose.q.y (), pose.q.z ());
    f << line << "POINTS " << c.size () << "\nDATA ascii\n";
    for (const auto &p : c)
    {
      std::snprintf (line, sizeof line, "%.17g %.17g %.17g %.9g %u\n", double (p.x) + shift.x (), double (p.y) + shift.y (),
                     double (p.z) + shift.z (), p.intensity, p.label);
      f << line;
    }
  }
}

TEST (PcdFilter, GeoreferencedFlightIsFilteredAsNearTheOrigin)
{
  Fixture fx;
  writeSequence (fx.dir / "near", 20);
  // The same flight 5,000 km north (UTM-like), its VIEWPOINTs in full precision.
  const Eigen::Vector3d S (500000.0, 5000000.0, 0.0);
  const auto files = arcfilter::SequenceReader::listInputs ({(fx.dir / "near").string ()});
  {
    arcfilter::PcdSequenceWriter far (fx.dir / "far");
    for (const auto &f : files)
    {
      arcfilter::Scan scan;
      arcfilter::SequenceReader::readFile (f, scan);
      scan.viewpoint_origin += S;
      pcl::Indices all (scan.points->size ());
      std::iota (all.begin (), all.end (), 0);
      far.write (scan, all);
    }
  }
  auto run = [&] (const std::string &tag, const std::string &extra) {
    return fx.run ((fx.dir / tag).string () + " -q --output-dir " + (fx.dir / ("out_" + tag)).string () + " --map " +
                   (fx.dir / (tag + ".bt")).string () + " --metrics " + (fx.dir / (tag + ".json")).string () + extra);
  };
  auto r = run ("near", "");
  ASSERT_EQ (r.rc, 0) << r.err;
  r = run ("far", "");
  ASSERT_EQ (r.rc, 0) << r.err;
  const auto mn = loadJson (fx.dir / "near.json"), mf = loadJson (fx.dir / "far.json");
  EXPECT_EQ (mn["origin"], (nlohmann::json{0.0, 0.0, 0.0}));
  EXPECT_EQ (mf["origin"], (nlohmann::json{500000.0, 5000000.0, 0.0}));
  EXPECT_EQ (arcfilter::readMapOrigin ((fx.dir / "far.bt").string ()), S);
  ASSERT_GT (mn["points_removed"].get<int> (), 0);
  EXPECT_EQ (mf["points_kept"], mn["points_kept"]);
  for (const auto &f : files)
  {
    const std::string near = slurp (fx.dir / "out_near" / f.filename ()), far = slurp (fx.dir / "out_far" / f.filename ());
    // Exactly the same points kept, byte for byte, and the VIEWPOINT written back as it was read.
    EXPECT_EQ (withoutViewpoint (near), withoutViewpoint (far)) << f.filename ();
    EXPECT_EQ (viewpointLine (far), viewpointLine (slurp (fx.dir / "far" / f.filename ()))) << f.filename ();
  }
  EXPECT_EQ (viewpointLine (slurp (fx.dir / "out_far" / "scan1.pcd")).substr (0, 32), "VIEWPOINT 500005.5 5000000 3 0.9");
  // The map is built in the local frame: the same tree, its origin beside it.
  EXPECT_EQ (slurp (fx.dir / "near.bt"), slurp (fx.dir / "far.bt"));
  // pcd_evaluate reads the origin back and scores both alike.
  const auto en = fx.runExe (PCD_EVALUATE_EXE, "--raw " + (fx.dir / "near").string () + " --filtered " +
                                                   (fx.dir / "out_near").string () + " --map " + (fx.dir / "near.bt").string ());
  const auto ef = fx.runExe (PCD_EVALUATE_EXE, "--raw " + (fx.dir / "far").string () + " --filtered " +
                                                   (fx.dir / "out_far").string () + " --map " + (fx.dir / "far.bt").string ());
  ASSERT_EQ (ef.rc, 0) << ef.err;
  EXPECT_EQ (ef.out, en.out);

  // World-frame points in FLOAT64 fields, 5,000 km away, against the same points near the origin.
  fs::create_directories (fx.dir / "near_w");
  fs::create_directories (fx.dir / "far_w");
  for (const auto &f : files)
  {
    arcfilter::Scan scan;
    arcfilter::SequenceReader::readFile (f, scan);
    Cloud world;
    arcfilter::toWorldFrame (scan, false, world);
    writeWorldPcd (fx.dir / "near_w" / f.filename (), world, Eigen::Vector3d::Zero (), false, scan.pose);
    writeWorldPcd (fx.dir / "far_w" / f.filename (), world, S, true, scan.pose);
  }
  ASSERT_EQ ((r = run ("near_w", " --frame world")).rc, 0) << r.err;
  ASSERT_EQ ((r = run ("far_w", " --frame world")).rc, 0) << r.err;
  EXPECT_EQ (loadJson (fx.dir / "far_w.json")["points_kept"], loadJson (fx.dir / "near_w.json")["points_kept"]);
  for (const auto &f : files)
  {
    arcfilter::Scan near, far;
    arcfilter::SequenceReader::readFile (fx.dir / "out_near_w" / f.filename (), near);
    arcfilter::SequenceReader::readFile (fx.dir / "out_far_w" / f.filename (), far);
    ASSERT_EQ (far.blob->fields[0].datatype, pcl::PCLPointField::FLOAT64) << "fields carried as they were";
    Cloud wn, wf;
    arcfilter::toWorldFrame (near, true, wn);
    arcfilter::toWorldFrame (far, true, wf, S);
    ASSERT_EQ (wn.size (), wf.size ()) << f.filename ();
    // A double holds 5,000 km to 1e-9 m: the far file cannot hold a float's last bits near 0.
    for (std::size_t i = 0; i < wn.size (); ++i)
      ASSERT_LT ((wn[i].getVector3fMap () - wf[i].getVector3fMap ()).norm (), 1e-6f) << f.filename () << " point " << i;
  }
}

TEST (PcdEvaluate, WarnsWhenTheResolutionDoesNotSuitTheData)
{
  Fixture fx;
  writeSequence (fx.dir / "in", 3);
  ASSERT_EQ (fx.run ((fx.dir / "in").string () + " -q --output-dir " + (fx.dir / "out").string ()).rc, 0);
  auto eval = [&] (const std::string &resolution) {
    return fx.runExe (PCD_EVALUATE_EXE, "--raw " + (fx.dir / "in").string () + " --filtered " + (fx.dir / "out").string () +
                                            " --resolution " + resolution);
  };
  auto r = eval ("1");
  EXPECT_EQ (r.rc, 0) << r.err;
  EXPECT_EQ (r.err, "");
  r = eval ("500");
  EXPECT_EQ (r.rc, 0) << r.err;
  EXPECT_NE (r.err.find ("warning: --resolution 500 m: only"), std::string::npos) << r.err;
  EXPECT_NE (r.err.find ("coarser than the scene"), std::string::npos) << r.err;
  r = eval ("0.0001");
  EXPECT_NE (r.err.find ("about one per point"), std::string::npos) << r.err;
  r = eval ("1e-6");
  EXPECT_NE (r.err.find ("beyond the voxel keys' reach"), std::string::npos) << r.err;
  EXPECT_EQ (countLines (r.err), 1u) << r.err;
}

TEST (PcdFilter, ConfigRerunsARunFromItsMetrics)
{
  Fixture fx;
  writeSequence (fx.dir / "in", 8);
  // A run with options away from the defaults, a flag and a list among them.
  std::ofstream poses (fx.dir / "poses.txt");
  int stamp = 0;
  for (const auto &f : arcfilter::SequenceReader::listInputs ({(fx.dir / "in").string ()}))
  {
    arcfilter::Scan scan;
    arcfilter::SequenceReader::readFile (f, scan);
    const auto &t = scan.pose.t;
    const auto &q = scan.pose.q;
    poses << 0.1 * stamp++ << ' ' << t.x () + 0.25 << ' ' << t.y () << ' ' << t.z () << ' ' << q.x () << ' ' << q.y () << ' '
          << q.z () << ' ' << q.w () << '\n';
  }
  poses.close ();
  auto r = fx.run ((fx.dir / "in").string () + " -q --ratf-without support reach --ring-spacing 1.5 --raycast --poses " +
                   (fx.dir / "poses.txt").string () + " --octree-resolution 0.5 --output-dir " +
                   (fx.dir / "a").string () + " --map " + (fx.dir / "a.bt").string () + " --metrics " + (fx.dir / "a.json").string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  const auto a = loadJson (fx.dir / "a.json");
  EXPECT_EQ (a["options"]["--ratf-without"], (nlohmann::json{"support", "reach"}));
  EXPECT_EQ (a["options"]["--raycast"], true);
  EXPECT_EQ (a["options"]["--poses"], (fx.dir / "poses.txt").string ());

  // From another folder, with only the outputs named: the same outputs, byte for byte.
  r = fx.runExe ("cd / && " PCD_FILTER_EXE, "-q --config " + (fx.dir / "a.json").string () + " --output-dir " +
                                               (fx.dir / "b").string () + " --map " + (fx.dir / "b.bt").string () +
                                               " --metrics " + (fx.dir / "b.json").string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  EXPECT_EQ (r.err, "") << "same build: no warning";
  for (const auto &e : fs::directory_iterator (fx.dir / "a"))
    EXPECT_EQ (slurp (e.path ()), slurp (fx.dir / "b" / e.path ().filename ())) << e.path ();
  EXPECT_EQ (slurp (fx.dir / "a.bt"), slurp (fx.dir / "b.bt"));
  const auto b = loadJson (fx.dir / "b.json");
  EXPECT_EQ (b["filter"], a["filter"]);
  EXPECT_EQ (b["inputs"]["files"], a["inputs"]["files"]);
  EXPECT_EQ (b["points_kept"], a["points_kept"]);

  // What the command line gives wins; options of another filter are left out, not refused.
  r = fx.run ("-q --config " + (fx.dir / "a.json").string () + " --filter tprf --radius 0.9 --metrics " +
              (fx.dir / "c.json").string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  const auto c = loadJson (fx.dir / "c.json");
  EXPECT_EQ (c["filter"]["type"], "tprf");
  EXPECT_EQ (c["filter"]["radius"].get<double> (), 0.9);
  EXPECT_EQ (c["options"]["--raycast"], true);
  EXPECT_EQ (c["octree_resolution"].get<double> (), 0.5);

  // Files that are no pcd_filter metrics: one line, usage exit.
  std::ofstream (fx.dir / "other.json") << "{\"tool\": {\"name\": \"pcd_evaluate\"}, \"options\": {}}";
  for (const std::string bad : {"poses.txt", "other.json", "missing.json"})
  {
    r = fx.run ("-q --config " + (fx.dir / bad).string ());
    EXPECT_EQ (r.rc, 2) << bad;
    EXPECT_EQ (countLines (r.err), 1u) << r.err;
    EXPECT_NE (r.err.find ("pcd_filter: error: --config "), std::string::npos) << r.err;
  }
  // The metrics may not overwrite the config they rerun.
  r = fx.run ("-q --config " + (fx.dir / "a.json").string () + " --metrics " + (fx.dir / "a.json").string ());
  EXPECT_EQ (r.rc, 1);
  EXPECT_NE (r.err.find ("is the input"), std::string::npos) << r.err;
}

TEST (PcdFilter, MetricsSayHowTheRunEndedAndWhatItRanWith)
{
  Fixture fx;
  writeSequence (fx.dir / "in", 3);
  auto r = fx.run ((fx.dir / "in").string () + " -q --ring-spacing 1.5 --metrics " + (fx.dir / "ok.json").string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  auto m = loadJson (fx.dir / "ok.json");
  EXPECT_EQ (m["status"], "ok");
  EXPECT_TRUE (m["error"].is_null ());
  EXPECT_EQ (m["tool"]["name"], "pcd_filter");
  EXPECT_FALSE (m["tool"]["version"].get<std::string> ().empty ());
  EXPECT_EQ (m["inputs"]["count"].get<int> (), 3);
  EXPECT_EQ (m["inputs"]["files"][0].get<std::string> (), (fx.dir / "in" / "scan0.pcd").string ());
  // The filter that ran, with its own parameters only: ratf has no TPRF radius.
  EXPECT_EQ (m["filter"]["type"], "ratf");
  EXPECT_EQ (m["filter"]["ring_spacing_deg"].get<double> (), 1.5);
  EXPECT_FALSE (m["filter"].contains ("radius"));
  EXPECT_TRUE (m["filter"]["rules"]["R10_track_support"].get<bool> ());
  EXPECT_TRUE (m["filter"]["rules"]["R11_mount_support"].get<bool> ());
  // Every option, the defaults included.
  EXPECT_EQ (m["options"]["--ring-spacing"], "1.5");
  EXPECT_EQ (m["options"]["--octree-resolution"], "1");
  EXPECT_EQ (m["options"]["--raycast"], false);

  r = fx.run ((fx.dir / "in").string () + " -q --filter tprf --radius 0.8 --metrics " + (fx.dir / "tprf.json").string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  m = loadJson (fx.dir / "tprf.json");
  EXPECT_EQ (m["filter"]["radius"].get<double> (), 0.8);
  EXPECT_NEAR (m["filter"]["beta"].get<double> (), 0.12, 1e-12);

  // A run that fails says so, with its error, and covers the scans done.
  std::ofstream (fx.dir / "in" / "scan1.pcd") << "not a point cloud\n";
  r = fx.run ((fx.dir / "in").string () + " -q --metrics " + (fx.dir / "failed.json").string ());
  EXPECT_EQ (r.rc, 1);
  m = loadJson (fx.dir / "failed.json");
  EXPECT_EQ (m["status"], "failed");
  EXPECT_NE (m["error"].get<std::string> ().find ("scan1.pcd"), std::string::npos) << m["error"];
  EXPECT_EQ (m["scans"].get<int> (), 1);
}

TEST (PcdFilter, TimingCsvQuotesFileNames)
{
  Fixture fx;
  writeSequence (fx.dir / "in", 2);
  fs::rename (fx.dir / "in" / "scan1.pcd", fx.dir / "in" / "scan1, \"odd\".pcd");
  ASSERT_EQ (fx.run ((fx.dir / "in").string () + " --filter none -q --timing-csv " + (fx.dir / "t.csv").string ()).rc, 0);
  std::ifstream f (fx.dir / "t.csv");
  std::string header, row0, row1;
  std::getline (f, header);
  std::getline (f, row0);
  std::getline (f, row1);
  EXPECT_EQ (row0.rfind ("0,\"scan0.pcd\",", 0), 0u) << row0;
  EXPECT_EQ (row1.rfind ("1,\"scan1, \"\"odd\"\".pcd\",", 0), 0u) << row1;
}

TEST (PcdFilter, NonFinitePointsAndEmptyScansAreCounted)
{
  Fixture fx;
  fs::create_directories (fx.dir / "in");
  Cloud a;
  for (int i = 0; i < 50; ++i)
    a.push_back ({0.1f * i, 0.f, 0.f, 1.f, 0u});
  a.push_back ({std::nanf (""), 0.f, 0.f, 1.f, 0u});
  a.push_back ({std::numeric_limits<float>::infinity (), 0.f, 0.f, 1.f, 0u});
  a.is_dense = false;
  pcl::io::savePCDFileBinary ((fx.dir / "in" / "0.pcd").string (), a);
  Cloud empty;
  pcl::io::savePCDFileBinary ((fx.dir / "in" / "1.pcd").string (), empty);
  pcl::io::savePCDFileBinary ((fx.dir / "in" / "2.pcd").string (), a);
  const auto r = fx.run ((fx.dir / "in").string () + " --metrics " + (fx.dir / "m.json").string () + " --output-dir " +
                         (fx.dir / "out").string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  const auto m = loadJson (fx.dir / "m.json");
  EXPECT_EQ (m["scans"], 3);
  EXPECT_EQ (m["empty_scans"], 1);
  EXPECT_EQ (m["points_non_finite"], 4);
  Cloud out;
  ASSERT_EQ (pcl::io::loadPCDFile ((fx.dir / "out" / "2.pcd").string (), out), 0);
  for (const auto &p : out)
    EXPECT_TRUE (std::isfinite (p.x));
}

TEST (PcdFilter, KittiMapIsConsistentWithViewpointPoses)
{
  const auto frames = arcfilter_test::sharedFrames ("kitti00");
  if (frames.empty ())
    GTEST_SKIP () << "../shared/data not present";
  Fixture fx;
  const auto dir = arcfilter_test::sharedData ("kitti00");
  auto r = fx.run (dir.string () + " --filter none -q --map " + (fx.dir / "k.bt").string () + " --metrics " +
                   (fx.dir / "k.json").string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  std::unique_ptr<octomap::OcTree> map (loadMap (fx.dir / "k.bt"));
  ASSERT_TRUE (map);

  // Count, for each occupied voxel, how many scans put a point in it (VIEWPOINT poses).
  std::map<std::tuple<int, int, int>, int> hits;
  for (const auto &f : frames)
  {
    pcl::PointCloud<pcl::PointXYZ> c;
    ASSERT_EQ (pcl::io::loadPCDFile (f.string (), c), 0);
    Eigen::Isometry3f T = Eigen::Isometry3f::Identity ();
    T.linear () = c.sensor_orientation_.toRotationMatrix ();
    T.translation () = c.sensor_origin_.head<3> ();
    std::set<std::tuple<int, int, int> > seen;
    for (const auto &p : c)
    {
      const Eigen::Vector3f w = T * p.getVector3fMap ();
      const auto k = map->coordToKey (w.x (), w.y (), w.z ());
      seen.insert ({k[0], k[1], k[2]});
    }
    for (const auto &k : seen)
      hits[k]++;
  }
  std::size_t occupied = 0, multi = 0;
  for (auto it = map->begin_leafs (); it != map->end_leafs (); ++it)
  {
    if (!map->isNodeOccupied (*it))
      continue;
    ++occupied;
    const auto k = it.getKey ();
    multi += hits[{k[0], k[1], k[2]}] > 1 ? 1 : 0;
  }
  ASSERT_GT (occupied, 1000u);
  EXPECT_GT (static_cast<double> (multi) / occupied, 0.6) << multi << " of " << occupied;

  // Ignoring the poses smears the static scene over the 14 m the car drives: more voxels.
  {
    std::ofstream f (fx.dir / "identity.txt");
    for (std::size_t i = 0; i < frames.size (); ++i)
      f << "1 0 0 0 0 1 0 0 0 0 1 0\n";
  }
  r = fx.run (dir.string () + " --filter none -q --poses " + (fx.dir / "identity.txt").string () + " --metrics " +
              (fx.dir / "id.json").string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  EXPECT_LT (loadJson (fx.dir / "k.json")["occupied_voxels"].get<double> (),
             0.8 * loadJson (fx.dir / "id.json")["occupied_voxels"].get<double> ());
}

namespace
{
  /** Start pcd_filter on \a args in the background; returns its pid. */
  pid_t
  spawnFilter (const std::vector<std::string> &args)
  {
    const pid_t pid = ::fork ();
    if (pid == 0)
    {
      std::vector<char *> argv;
      argv.push_back (const_cast<char *> (PCD_FILTER_EXE));
      for (const auto &a : args)
        argv.push_back (const_cast<char *> (a.c_str ()));
      argv.push_back (nullptr);
      const int null = ::open ("/dev/null", O_WRONLY);
      ::dup2 (null, STDOUT_FILENO);
      ::dup2 (null, STDERR_FILENO);
      ::execv (PCD_FILTER_EXE, argv.data ());
      ::_exit (127);
    }
    return pid;
  }
}

TEST (PcdFilter, SignalsFinishTheScanAndWriteValidOutputs)
{
  Fixture fx;
  writeSequence (fx.dir / "in", 120);
  for (const int sig : {SIGINT, SIGTERM})
  for (const char *threads : {"1", "2"})
  {
    SCOPED_TRACE (std::string ("--threads ") + threads);
    const std::string tag = std::to_string (sig) + "t" + threads;
    const auto out = fx.dir / ("out" + tag);
    const auto map = fx.dir / ("map" + tag + ".bt");
    const auto metrics = fx.dir / ("m" + tag + ".json");
    // --raycast makes each scan slow enough to be caught mid-run.
    const pid_t pid = spawnFilter ({(fx.dir / "in").string (), "--filter", "tprf", "--raycast", "--threads", threads, "--output-dir",
                                    out.string (), "--map", map.string (), "--metrics", metrics.string ()});
    ASSERT_GT (pid, 0);
    // Wait until a few scans are done, then signal.
    for (int i = 0; i < 3000; ++i)
    {
      std::error_code ec;
      std::size_t n = 0;
      if (fs::is_directory (out, ec))
        for (const auto &e : fs::directory_iterator (out, ec))
          n += e.path ().extension () == ".pcd" ? 1 : 0;
      if (n >= 3)
        break;
      ::usleep (10000);
    }
    ASSERT_EQ (::kill (pid, sig), 0);
    int status = 0;
    ASSERT_EQ (::waitpid (pid, &status, 0), pid);
    ASSERT_TRUE (WIFEXITED (status)) << "killed by signal " << WTERMSIG (status);
    EXPECT_EQ (WEXITSTATUS (status), 128 + sig);
    const auto m = loadJson (metrics);
    EXPECT_TRUE (m["interrupted"].get<bool> ());
    const auto scans = m["scans"].get<std::size_t> ();
    EXPECT_GE (scans, 3u);
    EXPECT_LT (scans, 120u);
    std::unique_ptr<octomap::OcTree> t (loadMap (map));
    ASSERT_TRUE (t);
    EXPECT_GT (t->size (), 0u);
    std::size_t written = 0;
    for (const auto &e : fs::directory_iterator (out))
    {
      if (e.path ().extension () != ".pcd")
        continue;  // the folder's manifest and lock
      Cloud c;
      EXPECT_EQ (pcl::io::loadPCDFile (e.path ().string (), c), 0) << e.path ();
      ++written;
    }
    EXPECT_EQ (written, scans);
  }
}

TEST (PcdFilter, ThreadsGiveIdenticalOutputs)
{
  Fixture fx;
  writeSequence (fx.dir / "in", 6);
  auto bytes = [] (const fs::path &p) {
    std::ifstream f (p, std::ios::binary);
    return std::string ((std::istreambuf_iterator<char> (f)), std::istreambuf_iterator<char> ());
  };
  int variant = 0;
  for (const char *filter : {"tprf", "ror", "tprf --batch", "ratf", "ratf --ratf-with free-space"})
  {
    const std::string v = std::to_string (variant++);
    for (const char *t : {"1", "2"})
    {
      const fs::path base = fx.dir / (v + "_" + t);
      fs::create_directories (base);
      ASSERT_EQ (fx.run ((fx.dir / "in").string () + " -q --filter " + filter + " --threads " + t + " --output-dir " +
                         (base / "out").string () + " --map " + (base / "map.bt").string () + " --timing-csv " +
                         (base / "t.csv").string ()).rc, 0);
    }
    for (int s = 0; s < 6; ++s)
    {
      const std::string name = "scan" + std::to_string (s) + ".pcd";
      const std::string sa = bytes (fx.dir / (v + "_1") / "out" / name);
      EXPECT_FALSE (sa.empty ());
      EXPECT_EQ (sa, bytes (fx.dir / (v + "_2") / "out" / name)) << filter << " " << name;
    }
    EXPECT_EQ (bytes (fx.dir / (v + "_1") / "map.bt"), bytes (fx.dir / (v + "_2") / "map.bt")) << filter;
    // The per-scan report: same scans, files, points and kept counts, in the same order.
    auto columns = [&] (const fs::path &p) {
      std::istringstream in (bytes (p));
      std::string line, out;
      while (std::getline (in, line))
      {
        std::size_t cut = 0;
        for (int c = 0; c < 4 && cut != std::string::npos; ++c)
          cut = line.find (',', cut + (c ? 1 : 0));
        out += line.substr (0, cut) + "\n";
      }
      return out;
    };
    const std::string report = columns (fx.dir / (v + "_1") / "t.csv");
    EXPECT_EQ (std::count (report.begin (), report.end (), '\n'), 7) << report;
    EXPECT_EQ (report, columns (fx.dir / (v + "_2") / "t.csv")) << filter;
    // Not vacuous: the filter kept points (scan,file,points,kept; batch mode reports -1, as it
    // releases scans later).
    if (std::string (filter).find ("--batch") == std::string::npos)
    {
      long long kept_total = 0;
      std::istringstream rows (report);
      std::string row;
      std::getline (rows, row);  // header
      while (std::getline (rows, row))
        kept_total += std::stoll (row.substr (row.rfind (',') + 1));
      EXPECT_GT (kept_total, 0) << filter;
    }
  }
}

TEST (PcdFilter, RatfWeakReturnsActOnlyOnFilesWithIntensity)
{
  // Two weak returns (intensity 0) at 10 m, 0.2 deg apart: R1 keeps both, R7 removes both. A
  // file without an intensity field reads intensity 0 everywhere, so R7 must not act on it.
  Fixture fx;
  const double a = 0.2 * M_PI / 180.0;
  Cloud c;
  c.push_back ({10.f, 0.f, 0.f, 0.f, 1u});
  c.push_back ({float (10.0 * std::cos (a)), float (10.0 * std::sin (a)), 0.f, 0.f, 1u});
  pcl::PointCloud<pcl::PointXYZ> xyz;
  for (const auto &p : c)
    xyz.push_back ({p.x, p.y, p.z});
  fs::create_directories (fx.dir / "i");
  fs::create_directories (fx.dir / "xyz");
  pcl::io::savePCDFileBinary ((fx.dir / "i" / "0.pcd").string (), c);
  pcl::io::savePCDFileBinary ((fx.dir / "xyz" / "0.pcd").string (), xyz);
  auto kept = [&] (const std::string &in, const std::string &extra) {
    const auto r = fx.run ((fx.dir / in).string () + " --filter ratf -q --metrics " + (fx.dir / "m.json").string () + extra);
    EXPECT_EQ (r.rc, 0) << r.err;
    return loadJson (fx.dir / "m.json")["points_kept"].get<int> ();
  };
  EXPECT_EQ (kept ("i", ""), 0);
  EXPECT_EQ (kept ("i", " --ratf-without weak"), 2);
  EXPECT_EQ (kept ("i", " --ratf-weak-intensity 0"), 2);  // nothing is below 0
  EXPECT_EQ (kept ("xyz", ""), 2);
}

TEST (PcdFilter, IndependentScansAreEachFilteredAsARunOfTheirOwn)
{
  Fixture fx;
  const std::string in = (fx.dir / "in").string ();
  auto r = fx.runExe (PCD_SIMULATE_EXE, "--scans 10 -q -o " + in);
  ASSERT_EQ (r.rc, 0) << r.err;
  r = fx.run (in + " -q --independent-scans --output-dir " + (fx.dir / "a").string () + " --metrics " +
              (fx.dir / "a.json").string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  EXPECT_FALSE (loadJson (fx.dir / "a.json")["filter"]["temporal_memory"].get<bool> ());
  r = fx.run (in + " -q --buffer-scans 1 --output-dir " + (fx.dir / "b").string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  r = fx.run (in + " -q --output-dir " + (fx.dir / "temporal").string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  int differ = 0, files = 0;
  for (const auto &e : fs::directory_iterator (in))
  {
    if (e.path ().extension () != ".pcd")
      continue;
    ++files;
    const auto name = e.path ().filename ();
    // Each scan filtered in a run of its own gives the same bytes.
    const fs::path alone = fx.dir / ("alone_" + name.stem ().string ());
    r = fx.run (e.path ().string () + " -q --output-dir " + alone.string ());
    ASSERT_EQ (r.rc, 0) << r.err;
    const std::string a = slurp (fx.dir / "a" / name);
    EXPECT_EQ (a, slurp (alone / name)) << name;
    EXPECT_EQ (a, slurp (fx.dir / "b" / name)) << name;
    differ += a != slurp (fx.dir / "temporal" / name);
  }
  EXPECT_EQ (files, 10);
  EXPECT_GT (differ, 0);  // memory of earlier scans changes what is kept
  r = fx.run (in + " -q --independent-scans --filter ror");
  EXPECT_EQ (r.rc, 2);
  EXPECT_NE (r.err.find ("--independent-scans does nothing with --filter ror (it is for ratf, tprf)"), std::string::npos) << r.err;
}

// A drone that sits on its pad for a second and then climbs, its poses all identity: the run finds
// the motion, says so once, and judges the scans from then on each on its own; the pad's scans,
// and a run of them alone (a sensor that never moved), keep the memory.
TEST (PcdFilter, ASparsePatternStillOnItsPadStaysTemporalThoughICPSlidesAlongTheGround)
{
  // An inverted Mid-360 on its pad sees mostly the ground a metre below, sampled elsewhere at
  // every scan. ICP has nothing to hold it along the ground and slides 0.1 m between scans 0 and
  // 5, beyond ratf's 0.1 m; the slide moves nothing off the ground, and the run stays temporal.
  Fixture fx;
  const fs::path in = fx.dir / "in";
  auto r = fx.runExe (PCD_SIMULATE_EXE, "--sensor mid360 --seed 2 --scans 8 -q -o " + in.string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  r = fx.run (in.string () + " -q --output-dir " + (fx.dir / "out").string () + " --metrics " + (fx.dir / "m.json").string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  EXPECT_EQ (r.err, "");
  const auto j = loadJson (fx.dir / "m.json");
  const auto &g = j["registration"];
  EXPECT_EQ (g["check"], "registered") << g.dump ();
  EXPECT_GT (g["displacement_m"].get<double> (), g["tolerance_m"].get<double> ()) << g.dump ();  // the slide
  EXPECT_LT (g["across_m"].get<double> (), 0.5 * g["tolerance_m"].get<double> ()) << g.dump ();
  EXPECT_TRUE (j["filter"]["temporal_memory"].get<bool> ());
}

TEST (PcdFilter, ConstantPosesOnAMovingSensorTurnTheMemoryOffAndAStillSensorKeepsIt)
{
  Fixture fx;
  const fs::path in = fx.dir / "in";
  auto r = fx.runExe (PCD_SIMULATE_EXE, "--scans 30 -q -o " + in.string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  const std::vector<fs::path> scans = arcfilter_test::pcdFiles (in);
  ASSERT_EQ (scans.size (), 30u);
  // The first scan whose true pose differs from the pad's (the simulator's VIEWPOINTs are the truth).
  std::size_t moves = 0;
  {
    arcfilter::Scan first, s;
    arcfilter::SequenceReader::readFile (scans[0], first);
    for (moves = 1; moves < scans.size (); ++moves)
    {
      arcfilter::SequenceReader::readFile (scans[moves], s);
      if ((s.pose.t - first.pose.t).norm () > 1e-3)
        break;
    }
  }
  ASSERT_GT (moves, 5u);
  ASSERT_LT (moves, 20u);
  const fs::path identity = fx.dir / "identity.tum", one = fx.dir / "one.tum";
  {
    std::ofstream f (identity), g (one);
    for (std::size_t i = 0; i < scans.size (); ++i)
      f << i * 0.1 << " 0 0 0 0 0 0 1\n";
    g << "0 0 0 0 0 0 0 1\n";
  }
  r = fx.run (in.string () + " -q --poses " + identity.string () + " --output-dir " + (fx.dir / "auto").string () +
              " --metrics " + (fx.dir / "auto.json").string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  const std::string said = "have the same pose but their scenes lie";
  ASSERT_NE (r.err.find (said), std::string::npos) << r.err;
  EXPECT_EQ (r.err.find (said), r.err.rfind (said)) << r.err;  // once
  EXPECT_EQ (std::count (r.err.begin (), r.err.end (), '\n'), 1) << r.err;
  const auto j = loadJson (fx.dir / "auto.json");
  EXPECT_EQ (j["registration"]["check"], "unregistered");
  const std::size_t off = j["registration"]["memory_off_from_scan"].get<std::size_t> ();
  // Found at the first check after the climb starts: checks at P = 5 (ratf's 0.5 s), 10, 20, ...
  EXPECT_GE (off, moves);
  EXPECT_LE (off, 2 * moves);
  EXPECT_FALSE (j["filter"]["temporal_memory"].get<bool> ());

  r = fx.run (in.string () + " -q --registered --poses " + identity.string () + " --output-dir " +
              (fx.dir / "kept").string () + " --metrics " + (fx.dir / "kept.json").string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  EXPECT_EQ (r.err, "");
  EXPECT_EQ (loadJson (fx.dir / "kept.json")["registration"]["check"], "off (--registered)");
  int differ = 0;
  for (std::size_t i = 0; i < scans.size (); ++i)
  {
    const auto name = scans[i].filename ();
    const std::string a = slurp (fx.dir / "auto" / name);
    if (i < off)  // judged with the memory, as --registered judges them
      EXPECT_EQ (a, slurp (fx.dir / "kept" / name)) << name;
    else
    {
      // judged as a run of that scan alone
      const fs::path alone = fx.dir / ("alone_" + name.stem ().string ());
      r = fx.run (scans[i].string () + " -q --poses " + one.string () + " --output-dir " + alone.string ());
      ASSERT_EQ (r.rc, 0) << r.err;
      EXPECT_EQ (a, slurp (alone / name)) << name;
      differ += a != slurp (fx.dir / "kept" / name);
    }
  }
  EXPECT_GT (differ, 0);

  // The pad's scans alone: a still sensor keeps its memory, as --registered would.
  const fs::path list = fx.dir / "pad.txt";
  {
    std::ofstream f (list);
    for (std::size_t i = 0; i < moves; ++i)
      f << scans[i].string () << "\n";
  }
  r = fx.run ("@" + list.string () + " -q --output-dir " + (fx.dir / "pad").string () + " --metrics " +
              (fx.dir / "pad.json").string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  EXPECT_EQ (r.err, "");
  const auto p = loadJson (fx.dir / "pad.json");
  EXPECT_EQ (p["registration"]["check"], "registered");
  EXPECT_LT (p["registration"]["displacement_m"].get<double> (), 0.05);
  EXPECT_TRUE (p["filter"]["temporal_memory"].get<bool> ());
  r = fx.run ("@" + list.string () + " -q --independent-scans --output-dir " + (fx.dir / "pad_alone").string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  int pad_differ = 0;
  for (std::size_t i = 0; i < moves; ++i)
    pad_differ += slurp (fx.dir / "pad" / scans[i].filename ()) != slurp (fx.dir / "pad_alone" / scans[i].filename ());
  EXPECT_GT (pad_differ, 0);

  for (const std::string bad : {"--registered --independent-scans", "--registered --filter ror", "--registered --buffer-scans 1"})
  {
    r = fx.run (in.string () + " -q " + bad);
    EXPECT_EQ (r.rc, 2) << bad;
    EXPECT_NE (r.err.find ("--registered"), std::string::npos) << r.err;
  }
}

// With no geometry options, the sensor's steps are measured from the first scan: the simulated
// VLP-16 is filtered exactly as with its values given. The same scans in a frame whose z is not the
// spin axis (points turned by R, VIEWPOINT by R^-1, so the world is unchanged) have their axis
// measured, and the same points are kept.
TEST (PcdFilter, TheSensorsGeometryIsMeasuredWhenNotGiven)
{
  Fixture fx;
  const fs::path in = fx.dir / "in", turned = fx.dir / "turned";
  auto r = fx.runExe (PCD_SIMULATE_EXE, "--scans 30 -q -o " + in.string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  r = fx.run (in.string () + " --output-dir " + (fx.dir / "auto").string () + " --metrics " + (fx.dir / "auto.json").string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  EXPECT_NE (r.out.find ("sensor: azimuth step 0.2 deg, ring spacing 2 deg (measured, from 000000.pcd)"), std::string::npos) << r.out;
  const auto j = loadJson (fx.dir / "auto.json");
  EXPECT_EQ (j["sensor_geometry"]["use"], "measured");
  EXPECT_EQ (j["sensor_geometry"]["pattern"], "rings");
  EXPECT_EQ (j["filter"]["azimuth_resolution_deg"].get<double> (), 0.2);
  EXPECT_EQ (j["filter"]["ring_spacing_deg"].get<double> (), 2.0);
  r = fx.run (in.string () + " -q --azimuth-resolution 0.2 --ring-spacing 2 --output-dir " + (fx.dir / "given").string () +
              " --metrics " + (fx.dir / "given.json").string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  EXPECT_FALSE (loadJson (fx.dir / "given.json").contains ("sensor_geometry"));  // nothing to measure
  const std::vector<fs::path> scans = arcfilter_test::pcdFiles (in);
  for (const auto &f : scans)
    EXPECT_EQ (slurp (fx.dir / "auto" / f.filename ()), slurp (fx.dir / "given" / f.filename ())) << f;

  // The turned frame: the spin axis becomes (0, -sin 50, cos 50) ... of the turned frame.
  const Eigen::Matrix3d R = Eigen::AngleAxisd (50.0 * M_PI / 180.0, Eigen::Vector3d::UnitX ()).toRotationMatrix ();
  fs::create_directories (turned);
  for (const auto &f : scans)
  {
    arcfilter::Scan s;
    arcfilter::SequenceReader::readFile (f, s);
    pcl::PointCloud<pcl::PointXYZI> c;
    pcl::io::loadPCDFile (f.string (), c);
    pcl::PointCloud<pcl::PointXYZI> t = c;
    for (auto &p : t)
      p.getVector3fMap () = (R * p.getVector3fMap ().cast<double> ()).cast<float> ();
    t.sensor_origin_ = c.sensor_origin_;
    t.sensor_orientation_ = (s.pose.q * Eigen::Quaterniond (R.transpose ())).cast<float> ();
    ASSERT_EQ (pcl::io::savePCDFileBinary ((turned / f.filename ()).string (), t), 0);
  }
  r = fx.run (turned.string () + " -q --output-dir " + (fx.dir / "turned_out").string () + " --metrics " +
              (fx.dir / "turned.json").string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  const auto t = loadJson (fx.dir / "turned.json");
  EXPECT_NEAR (t["sensor_geometry"]["tilt_deg"].get<double> (), 50.0, 0.1);
  const Eigen::Vector3d axis (t["filter"]["spin_axis"][0].get<double> (), t["filter"]["spin_axis"][1].get<double> (),
                              t["filter"]["spin_axis"][2].get<double> ());
  EXPECT_GT (std::abs (axis.dot (R.col (2))), std::cos (0.1 * M_PI / 180.0)) << axis.transpose ();
  std::size_t kept_auto = 0, kept_turned = 0, removed = 0;
  for (const auto &f : scans)
  {
    pcl::PointCloud<pcl::PointXYZI> a, b, raw;
    pcl::io::loadPCDFile ((fx.dir / "auto" / f.filename ()).string (), a);
    pcl::io::loadPCDFile ((fx.dir / "turned_out" / f.filename ()).string (), b);
    pcl::io::loadPCDFile (f.string (), raw);
    kept_auto += a.size ();
    kept_turned += b.size ();
    removed += raw.size () - a.size ();
  }
  ASSERT_GT (removed, 0u);
  // Rounding in the turn may move a point across a voxel face: a handful may differ.
  EXPECT_NEAR (static_cast<double> (kept_turned), static_cast<double> (kept_auto), 0.05 * removed + 2);
}

// Flights of other simulated sensors: pcd_filter, given no sensor option, measures each from its
// scans as the model built it, and a pattern without rings gets no ring rule.
TEST (PcdFilter, ASamplingThatChangesDuringARunIsMeasuredAgain)
{
  // A list of inputs from two sensors: 60 scans of the simulated VLP-16 (0.2 deg), then 20 of the
  // HDL-64E (0.17 deg, 4.4 times the returns). The sampling is measured again at the first
  // HDL-64E scan and the rest of the run is filtered with it, the same with 1 or 2 threads.
  Fixture fx;
  const fs::path a = fx.dir / "a", b = fx.dir / "b";
  auto r = fx.runExe (PCD_SIMULATE_EXE, "--scans 60 -q -o " + a.string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  r = fx.runExe (PCD_SIMULATE_EXE, "--sensor hdl64 --scans 20 -q -o " + b.string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  std::vector<fs::path> files;
  for (const fs::path &d : {a, b})
  {
    for (const auto &f : arcfilter_test::pcdFiles (d))
    {
      const fs::path named = d / (d.filename ().string () + "_" + f.filename ().string ());  // one output name each
      fs::rename (f, named);
      files.push_back (named);
    }
  }
  ASSERT_EQ (files.size (), 80u);
  const fs::path list = fx.dir / "both.txt";
  {
    std::ofstream f (list);
    for (const auto &p : files)
      f << p.string () << "\n";
  }
  for (const char *threads : {"1", "2"})
  {
    const std::string t = threads;
    r = fx.run ("@" + list.string () + " --threads " + t + " --output-dir " + (fx.dir / ("out" + t)).string () + " --metrics " +
                (fx.dir / ("m" + t + ".json")).string ());
    ASSERT_EQ (r.rc, 0) << r.err;
    EXPECT_NE (r.err.find ("b_000000.pcd: the sensor's sampling changed (rings, azimuth step 0.17 deg, was rings, azimuth step 0.2 deg)"),
               std::string::npos) << r.err;
    EXPECT_NE (r.out.find ("sensor: from b_000000.pcd on, azimuth step 0.17 deg"), std::string::npos) << r.out;
    const auto j = loadJson (fx.dir / ("m" + t + ".json"));
    const auto &e = j["sensor_geometry"]["epochs"];
    ASSERT_EQ (e.size (), 1u) << j["sensor_geometry"].dump ();
    EXPECT_EQ (e[0]["scan"].get<std::size_t> (), 60u);
    EXPECT_NEAR (e[0]["azimuth_resolution_deg"].get<double> (), 0.17, 0.002);
    EXPECT_TRUE (e[0]["rings"].get<bool> ());
    EXPECT_NEAR (j["filter"]["azimuth_resolution_deg"].get<double> (), 0.2, 1e-9);  // the first epoch's
  }
  for (const auto &f : files)
    EXPECT_EQ (slurp (fx.dir / "out1" / f.filename ()), slurp (fx.dir / "out2" / f.filename ())) << f.filename ();

  // One sensor: measured again (its return count moves as it climbs off the pad), never changed.
  r = fx.run (a.string () + " -q --metrics " + (fx.dir / "one.json").string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  EXPECT_EQ (r.err, "");
  const auto one = loadJson (fx.dir / "one.json")["sensor_geometry"];
  EXPECT_GE (one["checks"].get<int> (), 1) << one.dump ();
  EXPECT_TRUE (one["epochs"].empty ()) << one.dump ();
  // A sampling the user gave is the user's: never measured.
  r = fx.run ("@" + list.string () + " -q --azimuth-resolution 0.2 --ring-spacing 2 --metrics " + (fx.dir / "given.json").string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  EXPECT_EQ (r.err, "");
  EXPECT_FALSE (loadJson (fx.dir / "given.json").contains ("sensor_geometry"));
}

TEST (PcdFilter, EachSimulatedSensorIsMeasuredAsItsModelBuiltIt)
{
  Fixture fx;
  struct Want { const char *sensor; const char *pattern; double da, de_p90; };
  // da: the model's azimuth step; de: R8's window, the gap 90 % of returns have to their nearest
  // ring (the VLP-32C's 2.467 deg is its table's gap from -11.31 to -8.843 deg).
  for (const Want &w : {Want{"vlp32", "rings", 0.2, 2.47}, Want{"hdl64", "rings", 0.17, 0.5},
                        Want{"os1-64", "rings", 360.0 / 1024, 45.0 / 63}, Want{"mid360", "no rings", 0, 0},
                        Want{"avia", "no rings", 0, 0}})
  {
    SCOPED_TRACE (w.sensor);
    const fs::path in = fx.dir / w.sensor;
    auto r = fx.runExe (PCD_SIMULATE_EXE, std::string ("--sensor ") + w.sensor + " --scans 40 -q -o " + in.string ());
    ASSERT_EQ (r.rc, 0) << r.err;
    const fs::path json = fx.dir / (std::string (w.sensor) + ".json");
    r = fx.run (in.string () + " -q --metrics " + json.string ());
    ASSERT_EQ (r.rc, 0) << r.err;
    const auto j = loadJson (json);
    const auto &g = j["sensor_geometry"];
    EXPECT_EQ (g["pattern"], w.pattern) << g.dump ();
    {
      // How far the returns reach: the 99th percentile of the measured scan's ranges beyond the
      // airframe (0.5 m), in the sensor frame.
      char name[32];
      std::snprintf (name, sizeof name, "%06d.pcd", g["scan"].get<int> ());
      pcl::PointCloud<pcl::PointXYZ> c;
      ASSERT_EQ (pcl::io::loadPCDFile ((in / name).string (), c), 0);
      std::vector<double> ranges;
      for (const auto &p : c)
        if (p.getVector3fMap ().norm () > 0.5f)
          ranges.push_back (p.getVector3fMap ().norm ());
      std::sort (ranges.begin (), ranges.end ());
      ASSERT_FALSE (ranges.empty ());
      EXPECT_NEAR (g["range_p99_m"].get<double> (), ranges[static_cast<std::size_t> (0.99 * (ranges.size () - 1) + 0.5)], 0.01);
    }
    if (std::string (w.pattern) == "rings")
    {
      EXPECT_NEAR (j["filter"]["azimuth_resolution_deg"].get<double> (), w.da, 0.001);
      EXPECT_NEAR (j["filter"]["ring_spacing_deg"].get<double> (), w.de_p90, 0.01);
      EXPECT_TRUE (j["filter"]["rules"]["R8_ring_support"].get<bool> ());
      EXPECT_TRUE (j["filter"]["rings"].get<bool> ());
      if (std::string (w.sensor) == "vlp32")
      {
        // R8's gap by elevation: the VLP-32C's lowest laser (-25 deg) is 9.36 deg from the next
        // (-15.64), its middle ones 1/3 deg apart.
        const auto &t = j["filter"]["ring_gaps_deg"];
        ASSERT_GT (t.size (), 3u) << t.dump ();
        EXPECT_NEAR (t[0][0].get<double> (), -25.0, 0.5) << t.dump ();
        EXPECT_NEAR (t[0][1].get<double> (), 25.0 - 15.639, 0.05) << t.dump ();
        double least = 1e9;
        for (const auto &e : t)
          least = std::min (least, e[1].get<double> ());
        EXPECT_NEAR (least, 1.0 / 3.0, 0.01) << t.dump ();
      }
    }
    else
    {
      EXPECT_FALSE (j["filter"]["rules"]["R8_ring_support"].get<bool> ());
      EXPECT_FALSE (j["filter"]["rings"].get<bool> ());  // R9's ring-free form
      EXPECT_GT (j["filter"]["azimuth_resolution_deg"].get<double> (), 0.05);  // the spacing between returns
    }
  }
  // The Avia looks down from its pad at first, inside its minimum range: the first scans are
  // empty, and the geometry comes from the first that has returns.
  EXPECT_GT (loadJson (fx.dir / "avia.json")["sensor_geometry"]["scan"].get<int> (), 0);
}
