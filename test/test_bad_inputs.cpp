// The bad-input matrix of docs/reliability.md: every row is one case here, run through pcd_filter.
// Across all of them: no crash, one clear line naming the file and the problem, and nothing
// written before the failure left invalid.
#include <arcfilter/point_types.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <limits>

#include <octomap/OcTree.h>
#include <pcl/io/pcd_io.h>

#include "cli_utils.h"

namespace fs = std::filesystem;
using arcfilter_test::Fixture;
using arcfilter_test::Run;
using Cloud = pcl::PointCloud<arcfilter::PointXYZIL>;

namespace
{
  std::string
  readAll (const fs::path &p)
  {
    std::ifstream f (p, std::ios::binary);
    return std::string ((std::istreambuf_iterator<char> (f)), std::istreambuf_iterator<char> ());
  }

  void
  writeAll (const fs::path &p, const std::string &s)
  {
    std::ofstream f (p, std::ios::binary | std::ios::trunc);
    f << s;
  }

  Cloud
  grid (int n, float z0 = 0.f)
  {
    Cloud c;
    for (int i = 0; i < n; ++i)
      c.push_back ({0.2f * (i % 20), 0.2f * static_cast<float> (i / 20), z0, 10.f, 0u});
    return c;
  }

  const std::string kHead3 = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n";

  /** A folder "in" with a good scan 0.pcd, and the case's file as 1.pcd unless the case says otherwise. */
  struct Case
  {
    std::string id;
    std::function<std::string (const Fixture &)> setup;  // returns extra arguments
    int rc;
    std::string message;  // expected in the single stderr line ("" : no stderr at all)
    std::function<void (const Fixture &)> check;          // what was written
  };

  void
  goodScan (const Fixture &fx, const std::string &name = "0.pcd", int n = 400)
  {
    fs::create_directories (fx.dir / "in");
    pcl::io::savePCDFileBinary ((fx.dir / "in" / name).string (), grid (n));
  }

  void
  mapAndMetricsValid (const Fixture &fx, int scans)
  {
    octomap::OcTree t (0.1);
    EXPECT_TRUE (t.readBinary ((fx.dir / "map.bt").string ()));
    const auto m = arcfilter_test::loadJson (fx.dir / "m.json");
    EXPECT_EQ (m["scans"].get<int> (), scans);
  }

  std::string outputs (const Fixture &fx)
  {
    return " --map " + (fx.dir / "map.bt").string () + " --metrics " + (fx.dir / "m.json").string () +
           " --output-dir " + (fx.dir / "out").string ();
  }

  std::vector<Case>
  cases ()
  {
    std::vector<Case> v;
    auto in = [] (const Fixture &fx) { return (fx.dir / "in").string (); };
    auto stopped_after_one = [] (const Fixture &fx) {
      mapAndMetricsValid (fx, 1);
      Cloud c;
      EXPECT_EQ (pcl::io::loadPCDFile ((fx.dir / "out" / "0.pcd").string (), c), 0);
      EXPECT_FALSE (fs::exists (fx.dir / "out" / "1.pcd"));
    };
    auto bad_file = [&] (const std::string &id, std::function<std::string ()> bytes, const std::string &msg) {
      v.push_back ({id, [=] (const Fixture &fx) {
                      goodScan (fx);
                      writeAll (fx.dir / "in" / "1.pcd", bytes ());
                      // tprf keeps the grid scan's points (ratf, the default, needs lidar-like
                      // sampling), and PCL's loader, used below, misbehaves on an empty cloud.
                      return in (fx) + outputs (fx) + " --filter tprf";
                    }, 1, "1.pcd: " + msg, stopped_after_one});
    };
    const std::string good = [] {
      const auto p = fs::temp_directory_path () / ("arcfilter_good_" + std::to_string (::getpid ()) + ".pcd");
      pcl::io::savePCDFileBinary (p.string (), grid (400));
      auto s = readAll (p);
      fs::remove (p);
      return s;
    } ();
    const std::string good_c = [] {
      const auto p = fs::temp_directory_path () / ("arcfilter_goodc_" + std::to_string (::getpid ()) + ".pcd");
      pcl::PCDWriter w;
      w.writeBinaryCompressed (p.string (), grid (400));
      auto s = readAll (p);
      fs::remove (p);
      return s;
    } ();

    bad_file ("zero_byte", [] { return std::string (); }, "empty file (0 bytes)");
    bad_file ("truncated_ascii", [] { return kHead3 + "WIDTH 3\nHEIGHT 1\nPOINTS 3\nDATA ascii\n1 2 3\n4 5"; },
              "ascii point 1 has too few values");
    bad_file ("truncated_ascii_lines", [] { return kHead3 + "WIDTH 3\nHEIGHT 1\nPOINTS 3\nDATA ascii\n1 2 3\n"; },
              "truncated ascii data: 1 of 3 points");
    bad_file ("truncated_binary", [=] { return good.substr (0, good.size () - 100); }, "truncated binary data");
    bad_file ("truncated_compressed", [=] { return good_c.substr (0, good_c.size () - 20); }, "truncated compressed data");
    bad_file ("corrupt_compressed_block", [=] {
                std::string s = good_c;
                s[s.find ("DATA binary_compressed\n") + 23 + 8] = static_cast<char> (0xff);
                return s;
              }, "corrupt compressed block");
    bad_file ("points_disagree", [] { return kHead3 + "WIDTH 2\nHEIGHT 1\nPOINTS 3\nDATA ascii\n1 2 3\n4 5 6\n"; },
              "POINTS 3 disagrees with WIDTH x HEIGHT = 2");
    bad_file ("width_beyond_data", [=] {
                std::string s = good;
                const auto a = s.find ("WIDTH 400"), b = s.find ("POINTS 400");
                s.replace (b, 10, "POINTS 800");
                s.replace (a, 9, "WIDTH 800");
                return s;
              }, "truncated binary data");
    bad_file ("huge_width_claim", [] { return kHead3 + "WIDTH 900000000\nHEIGHT 1\nDATA ascii\n1 2 3\n"; },
              "truncated ascii data: 6 bytes cannot hold 900000000 points");
    bad_file ("height_below_data", [] { return kHead3 + "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n4 5 6\n"; },
              "more ascii data than WIDTH x HEIGHT = 1 points");
    bad_file ("duplicated_field", [] { return "VERSION 0.7\nFIELDS x y y\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nDATA ascii\n1 2 3\n"; },
              "duplicated field 'y'");
    bad_file ("unknown_header_line", [] { return kHead3 + "COLOR red\nWIDTH 1\nHEIGHT 1\nDATA ascii\n1 2 3\n"; },
              "unknown header line 'COLOR'");
    bad_file ("not_a_pcd", [] { return std::string ("\x89PNG\r\n\x1a\n binary junk\n", 20); },
              "unknown header line '\\x89PNG");  // the binary byte escaped, not printed raw
    bad_file ("nan_viewpoint", [] { return kHead3 + "WIDTH 1\nHEIGHT 1\nVIEWPOINT nan 0 0 1 0 0 0\nDATA ascii\n1 2 3\n"; },
              "VIEWPOINT has a NaN or Inf value");
    bad_file ("inf_viewpoint", [] { return kHead3 + "WIDTH 1\nHEIGHT 1\nVIEWPOINT 0 inf 0 1 0 0 0\nDATA ascii\n1 2 3\n"; },
              "VIEWPOINT has a NaN or Inf value");
    bad_file ("zero_quaternion", [] { return kHead3 + "WIDTH 1\nHEIGHT 1\nVIEWPOINT 0 0 0 0 0 0 0\nDATA ascii\n1 2 3\n"; },
              "VIEWPOINT quaternion is zero");
    bad_file ("non_unit_quaternion", [] { return kHead3 + "WIDTH 1\nHEIGHT 1\nVIEWPOINT 0 0 0 2 0 0 0\nDATA ascii\n1 2 3\n"; },
              "VIEWPOINT quaternion norm is 2.000000, not 1");

    v.push_back ({"unknown_field_carried", [=] (const Fixture &fx) {
                    fs::create_directories (fx.dir / "in");
                    writeAll (fx.dir / "in" / "1.pcd", "VERSION 0.7\nFIELDS x y z ring\nSIZE 4 4 4 2\nTYPE F F F U\nCOUNT 1 1 1 1\n"
                                                       "WIDTH 2\nHEIGHT 1\nDATA ascii\n0 0 0 7\n0.1 0 0 9\n");
                    return in (fx) + outputs (fx) + " --filter none";
                  }, 0, "", [] (const Fixture &fx) {
                    EXPECT_NE (readAll (fx.dir / "out" / "1.pcd").find ("FIELDS x y z ring"), std::string::npos);
                    mapAndMetricsValid (fx, 1);
                  }});
    v.push_back ({"int64_fields_carried", [=] (const Fixture &fx) {
                    // A timestamp in nanoseconds (U 8, beyond a double's 53 bits) and a signed I 8.
                    fs::create_directories (fx.dir / "in");
                    std::string data;
                    for (int k = 0; k < 3; ++k)
                    {
                      const float xyz[3] = {0.1f * k, 0.f, 0.f};
                      const std::uint64_t stamp = 1734400000123456789ull + static_cast<std::uint64_t> (k);
                      const std::int64_t id = -5 - k;
                      data.append (reinterpret_cast<const char *> (xyz), 12);
                      data.append (reinterpret_cast<const char *> (&stamp), 8);
                      data.append (reinterpret_cast<const char *> (&id), 8);
                    }
                    writeAll (fx.dir / "in" / "1.pcd", "VERSION 0.7\nFIELDS x y z t id\nSIZE 4 4 4 8 8\nTYPE F F F U I\n"
                                                       "COUNT 1 1 1 1 1\nWIDTH 3\nHEIGHT 1\nPOINTS 3\nDATA binary\n" + data);
                    writeAll (fx.dir / "payload", data);
                    return in (fx) + outputs (fx) + " --filter none";
                  }, 0, "", [] (const Fixture &fx) {
                    const std::string out = readAll (fx.dir / "out" / "1.pcd");
                    EXPECT_NE (out.find ("SIZE 4 4 4 8 8\nTYPE F F F U I\n"), std::string::npos) << out.substr (0, 200);
                    const auto at = out.find ("DATA binary\n");
                    ASSERT_NE (at, std::string::npos);
                    EXPECT_EQ (out.substr (at + 12), readAll (fx.dir / "payload")) << "carried byte for byte";
                    mapAndMetricsValid (fx, 1);
                  }});
    v.push_back ({"fields_change", [=] (const Fixture &fx) {
                    goodScan (fx);
                    pcl::PointCloud<pcl::PointXYZ> c;
                    c.push_back ({1.f, 1.f, 1.f});
                    pcl::io::savePCDFileBinary ((fx.dir / "in" / "1.pcd").string (), c);
                    return in (fx) + outputs (fx);
                  }, 0, "1.pcd: fields change from 'x y z intensity label' to 'x y z'", [] (const Fixture &fx) {
                    mapAndMetricsValid (fx, 2);
                  }});
    v.push_back ({"fields_change_lior", [=] (const Fixture &fx) {
                    goodScan (fx);
                    pcl::PointCloud<pcl::PointXYZ> c;
                    c.push_back ({1.f, 1.f, 1.f});
                    pcl::io::savePCDFileBinary ((fx.dir / "in" / "1.pcd").string (), c);
                    return in (fx) + outputs (fx) + " --filter lior";
                  }, 1, "1.pcd: the lior filter needs an 'intensity' field", stopped_after_one});
    v.push_back ({"nan_inf_points", [=] (const Fixture &fx) {
                    goodScan (fx);
                    Cloud c = grid (100);
                    c[3].x = std::numeric_limits<float>::quiet_NaN ();
                    c[4].z = std::numeric_limits<float>::infinity ();
                    c.is_dense = false;
                    pcl::io::savePCDFileBinary ((fx.dir / "in" / "1.pcd").string (), c);
                    return in (fx) + outputs (fx);
                  }, 0, "", [] (const Fixture &fx) {
                    mapAndMetricsValid (fx, 2);
                    EXPECT_EQ (arcfilter_test::loadJson (fx.dir / "m.json")["points_non_finite"], 2);
                  }});
    v.push_back ({"beyond_octree_range", [=] (const Fixture &fx) {
                    goodScan (fx);
                    Cloud c = grid (100);
                    for (int i = 0; i < 10; ++i)
                      c.push_back ({1e6f, 0.2f * i, 0.f, 0.f, 0u});  // ~1000 km: beyond +-32.8 km at 1 m
                    pcl::io::savePCDFileBinary ((fx.dir / "in" / "1.pcd").string (), c);
                    return in (fx) + outputs (fx) + " --filter none";
                  }, 0, "", [] (const Fixture &fx) {
                    mapAndMetricsValid (fx, 2);
                    EXPECT_EQ (arcfilter_test::loadJson (fx.dir / "m.json")["points_out_of_map_range"], 10);
                  }});
    v.push_back ({"poses_too_few", [=] (const Fixture &fx) {
                    goodScan (fx);
                    goodScan (fx, "1.pcd");
                    writeAll (fx.dir / "poses.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n");
                    return in (fx) + outputs (fx) + " --poses " + (fx.dir / "poses.txt").string ();
                  }, 1, "poses.txt: 1 poses for 2 scans", [] (const Fixture &fx) {
                    EXPECT_FALSE (fs::exists (fx.dir / "map.bt"));
                    EXPECT_FALSE (fs::exists (fx.dir / "out"));
                    // The metrics say the run failed, and why: a stale success cannot stand.
                    const auto m = arcfilter_test::loadJson (fx.dir / "m.json");
                    EXPECT_EQ (m["status"], "failed");
                    EXPECT_NE (m["error"].get<std::string> ().find ("1 poses for 2 scans"), std::string::npos);
                    EXPECT_EQ (m["scans"].get<int> (), 0);
                  }});
    v.push_back ({"poses_too_many", [=] (const Fixture &fx) {
                    goodScan (fx);
                    writeAll (fx.dir / "poses.txt", "0 0 0 0 0 0 0 1\n0.1 0 0 0 0 0 0 1\n");
                    return in (fx) + outputs (fx) + " --poses " + (fx.dir / "poses.txt").string ();
                  }, 1, "poses.txt: 2 poses for 1 scans", [] (const Fixture &fx) {
                    EXPECT_FALSE (fs::exists (fx.dir / "map.bt"));
                  }});
    v.push_back ({"poses_malformed", [=] (const Fixture &fx) {
                    goodScan (fx);
                    writeAll (fx.dir / "poses.txt", "0 0 0 0 0 0 zero 1\n");
                    return in (fx) + " --poses " + (fx.dir / "poses.txt").string ();
                  }, 1, "poses.txt:1: not a number: 'zero 1'", nullptr});
    v.push_back ({"unreadable_file", [=] (const Fixture &fx) {
                    goodScan (fx);
                    goodScan (fx, "1.pcd");
                    fs::permissions (fx.dir / "in" / "1.pcd", fs::perms::none);
                    // root reads anything: then a dangling symlink stands in for the unreadable file
                    if (::geteuid () == 0)
                    {
                      fs::remove (fx.dir / "in" / "1.pcd");
                      fs::create_symlink (fx.dir / "gone.pcd", fx.dir / "in" / "1.pcd");
                      return (fx.dir / "in" / "0.pcd").string () + " " + (fx.dir / "in" / "1.pcd").string () + outputs (fx);
                    }
                    return in (fx) + outputs (fx);
                  }, 1, ::geteuid () == 0 ? "1.pcd: no such file or directory" : "1.pcd: cannot read: Permission denied",
                  [] (const Fixture &fx) { EXPECT_FALSE (fs::exists (fx.dir / "map.bt")); }});
    v.push_back ({"directory_symlink_loop", [=] (const Fixture &fx) {
                    goodScan (fx);
                    fs::create_directory_symlink (fx.dir / "in", fx.dir / "in" / "loop");      // in/loop -> in
                    fs::create_symlink (fx.dir / "in" / "b.pcd", fx.dir / "in" / "a.pcd");     // a -> b -> a
                    fs::create_symlink (fx.dir / "in" / "a.pcd", fx.dir / "in" / "b.pcd");
                    return in (fx) + outputs (fx);
                  }, 0, "", [] (const Fixture &fx) { mapAndMetricsValid (fx, 1); }});
    v.push_back ({"symlink_loop_named", [=] (const Fixture &fx) {
                    goodScan (fx);
                    fs::create_symlink (fx.dir / "in" / "b.pcd", fx.dir / "in" / "a.pcd");
                    fs::create_symlink (fx.dir / "in" / "a.pcd", fx.dir / "in" / "b.pcd");
                    return (fx.dir / "in" / "a.pcd").string ();
                  }, 1, "a.pcd: Too many levels of symbolic links", nullptr});
    v.push_back ({"output_dir_is_a_file", [=] (const Fixture &fx) {
                    goodScan (fx);
                    writeAll (fx.dir / "blocker", "x");
                    return in (fx) + " --output-dir " + (fx.dir / "blocker").string ();
                  }, 1, "blocker (--output-dir): is a file, not a folder", nullptr});
    v.push_back ({"map_path_is_a_directory", [=] (const Fixture &fx) {
                    goodScan (fx);
                    fs::create_directories (fx.dir / "mapdir");
                    return in (fx) + " --map " + (fx.dir / "mapdir").string ();
                  }, 1, "mapdir (--map): is a folder, not a file", nullptr});
    v.push_back ({"metrics_dir_missing", [=] (const Fixture &fx) {
                    goodScan (fx);
                    return in (fx) + " --metrics " + (fx.dir / "no" / "m.json").string () + " --map " +
                           (fx.dir / "maps" / "a" / "map.bt").string ();
                  }, 0, "", [] (const Fixture &fx) {
                    // Every output's missing folders are made, as --output-dir's are.
                    EXPECT_EQ (arcfilter_test::loadJson (fx.dir / "no" / "m.json")["scans"].get<int> (), 1);
                    octomap::OcTree t (0.1);
                    EXPECT_TRUE (t.readBinary ((fx.dir / "maps" / "a" / "map.bt").string ()));
                  }});
    // No output may destroy an input or another output: refused before anything is written.
    const auto untouched = [] (const Fixture &fx) {
      Cloud c;
      EXPECT_EQ (pcl::io::loadPCDFile ((fx.dir / "in" / "0.pcd").string (), c), 0);
      EXPECT_EQ (c.size (), 400u) << "the input is intact";
      for (const auto &e : fs::directory_iterator (fx.dir / "in"))
        EXPECT_TRUE (e.path ().filename () == "0.pcd" || e.path ().filename () == "1.pcd") << "written: " << e.path ();
      EXPECT_FALSE (fs::exists (fx.dir / "out"));
    };
    v.push_back ({"output_dir_is_input", [=] (const Fixture &fx) {
                    goodScan (fx);
                    return in (fx) + " --output-dir " + in (fx);
                  }, 1, "in (--output-dir) holds the input", untouched});
    v.push_back ({"output_dir_is_input_via_symlink", [=] (const Fixture &fx) {
                    goodScan (fx);
                    fs::create_directory_symlink (fx.dir / "in", fx.dir / "alias");
                    return in (fx) + " --output-dir " + (fx.dir / "alias").string ();
                  }, 1, "alias (--output-dir) holds the input", untouched});
    v.push_back ({"output_dir_is_input_files_named", [=] (const Fixture &fx) {
                    goodScan (fx);
                    return (fx.dir / "in" / "0.pcd").string () + " --output-dir " + (fx.dir / "in" / ".." / "in").string ();
                  }, 1, "(--output-dir) holds the input", untouched});
    v.push_back ({"output_dir_above_input", [=] (const Fixture &fx) {
                    // A folder above the input's holds files (the input's folder): the outputs
                    // would mix with them, so it is refused like any used folder.
                    goodScan (fx);
                    return in (fx) + " --filter tprf --output-dir " + fx.dir.string ();
                  }, 1, "already holds", [] (const Fixture &fx) {
                    Cloud c;
                    EXPECT_EQ (pcl::io::loadPCDFile ((fx.dir / "in" / "0.pcd").string (), c), 0);
                    EXPECT_EQ (c.size (), 400u) << "the input is intact";
                    EXPECT_FALSE (fs::exists (fx.dir / "0.pcd"));
                  }});
    v.push_back ({"output_dir_trailing_slash", [=] (const Fixture &fx) {
                    goodScan (fx);
                    return in (fx) + " --output-dir " + (fx.dir / "nothere" / ".." / "in").string () + "/";
                  }, 1, "(--output-dir) holds the input", untouched});
    v.push_back ({"metrics_is_input", [=] (const Fixture &fx) {
                    goodScan (fx);
                    return in (fx) + " --metrics " + (fx.dir / "in" / "0.pcd").string ();
                  }, 1, "0.pcd (--metrics) is the input", untouched});
    v.push_back ({"map_is_input_hard_link", [=] (const Fixture &fx) {
                    goodScan (fx);
                    fs::create_hard_link (fx.dir / "in" / "0.pcd", fx.dir / "other.bt");
                    return in (fx) + " --map " + (fx.dir / "other.bt").string ();
                  }, 1, "other.bt (--map) is the input", untouched});
    v.push_back ({"timing_csv_is_pose_file", [=] (const Fixture &fx) {
                    goodScan (fx);
                    writeAll (fx.dir / "poses.csv", "0 0 0 0 0 0 0 1\n");
                    return in (fx) + " --poses " + (fx.dir / "poses.csv").string () + " --poses-format tum --timing-csv " +
                           (fx.dir / "poses.csv").string ();
                  }, 1, "poses.csv (--timing-csv) is the input", [] (const Fixture &fx) {
                    EXPECT_EQ (readAll (fx.dir / "poses.csv"), "0 0 0 0 0 0 0 1\n");
                  }});
    v.push_back ({"list_file_is_output", [=] (const Fixture &fx) {
                    goodScan (fx);
                    writeAll (fx.dir / "list.json", (fx.dir / "in" / "0.pcd").string () + "\n");
                    return "@" + (fx.dir / "list.json").string () + " --metrics " + (fx.dir / "list.json").string ();
                  }, 1, "list.json (--metrics) is the input", [] (const Fixture &fx) {
                    EXPECT_EQ (readAll (fx.dir / "list.json"), (fx.dir / "in" / "0.pcd").string () + "\n");
                  }});
    v.push_back ({"world_frame_pose_far", [=] (const Fixture &fx) {
                    // Georeferenced world-frame points with a zero VIEWPOINT: ranges would be wrong.
                    fs::create_directories (fx.dir / "in");
                    writeAll (fx.dir / "in" / "0.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nCOUNT 1 1 1\n"
                              "WIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n"
                              "512370.123 5412340.456 99.5\n512380.001 5412350.002 98.25\n");
                    return in (fx) + " --frame world --output-dir " + (fx.dir / "out").string ();
                  }, 0, "0.pcd: its sensor pose is 5437 km from its points (--frame world)", [] (const Fixture &fx) {
                    EXPECT_TRUE (fs::exists (fx.dir / "out" / "0.pcd"));
                  }});
    v.push_back ({"list_file_nul_byte", [=] (const Fixture &fx) {
                    goodScan (fx);
                    writeAll (fx.dir / "scans.txt", (fx.dir / "in" / "0.pcd").string () + "\n" + std::string ("x\0y\n", 4));
                    return (fx.dir / "scans.txt").string () + " --metrics " + (fx.dir / "m.json").string ();
                  }, 1, "scans.txt: line 2 holds a NUL byte", [] (const Fixture &fx) {
                    EXPECT_FALSE (fs::exists (fx.dir / "m.json"));
                  }});
    v.push_back ({"two_outputs_one_file", [=] (const Fixture &fx) {
                    goodScan (fx);
                    return in (fx) + " --output-dir " + (fx.dir / "out").string () + " --map " +
                           (fx.dir / "out" / "0.pcd").string ();
                  }, 1, "0.pcd (--map) is also written by --output-dir", [] (const Fixture &fx) {
                    EXPECT_FALSE (fs::exists (fx.dir / "out"));
                  }});
    v.push_back ({"two_outputs_one_file_aliased", [=] (const Fixture &fx) {
                    goodScan (fx);
                    return in (fx) + " --metrics " + (fx.dir / "m.json").string () + " --timing-csv " +
                           (fx.dir / "x" / ".." / "m.json").string ();
                  }, 1, "are the same file", nullptr});
    v.push_back ({"same_names_two_folders", [=] (const Fixture &fx) {
                    for (const char *d : {"flight1", "flight2"})
                    {
                      fs::create_directories (fx.dir / d);
                      pcl::io::savePCDFileBinary ((fx.dir / d / "scan_00000.pcd").string (), grid (400));
                    }
                    return (fx.dir / "flight1").string () + " " + (fx.dir / "flight2").string () + " --output-dir " +
                           (fx.dir / "out").string ();
                  }, 1, "two inputs are named scan_00000.pcd", [] (const Fixture &fx) {
                    EXPECT_FALSE (fs::exists (fx.dir / "out"));
                  }});
    v.push_back ({"snapshot_not_png", [=] (const Fixture &fx) {
                    goodScan (fx);
                    return in (fx) + " --output-dir " + (fx.dir / "out").string () + " --snapshot " +
                           (fx.dir / "x.jpg").string ();
                  }, 1, "x.jpg (--snapshot): must end in .png", [] (const Fixture &fx) {
                    EXPECT_FALSE (fs::exists (fx.dir / "out"));
                  }});
    v.push_back ({"map_unwritable_folder", [=] (const Fixture &fx) {
                    goodScan (fx);
                    writeAll (fx.dir / "afile", "x");
                    return in (fx) + " --output-dir " + (fx.dir / "out").string () + " --map " +
                           (fx.dir / "afile" / "map.bt").string ();
                  }, 1, "afile is a file, not a folder", [] (const Fixture &fx) {
                    EXPECT_FALSE (fs::exists (fx.dir / "out")) << "checked before the first scan";
                  }});
    v.push_back ({"disk_full", [=] (const Fixture &fx) {
                    goodScan (fx, "0.pcd", 400);     // ~8 KB filtered
                    goodScan (fx, "1.pcd", 20000);   // ~400 KB: over the 100 KB file-size limit
                    // keeps all 400 of these points; two unrelated scans, their poses trusted
                    return in (fx) + outputs (fx) + " --filter tprf --registered";
                  }, 1, "1.pcd: cannot write filtered scan", [] (const Fixture &fx) {
                    Cloud c;
                    EXPECT_EQ (pcl::io::loadPCDFile ((fx.dir / "out" / "0.pcd").string (), c), 0);
                    EXPECT_EQ (c.size (), 400u);
                    for (const auto &e : fs::directory_iterator (fx.dir / "out"))
                    {
                      if (e.path ().filename () != ".arcfilter-manifest.json" && e.path ().filename () != ".arcfilter.lock")
                      {
                        EXPECT_EQ (e.path ().filename (), "0.pcd") << "left behind: " << e.path ();
                      }
                    }
                    mapAndMetricsValid (fx, 1);
                  }});
    v.push_back ({"empty_directory", [=] (const Fixture &fx) {
                    fs::create_directories (fx.dir / "in");
                    return in (fx);
                  }, 1, "in: directory has no .pcd files", nullptr});
    return v;
  }
}

class BadInput : public ::testing::TestWithParam<std::size_t>
{
};

TEST_P (BadInput, OneClearLineNoCrashOutputsValid)
{
  const auto all = cases ();
  const Case &c = all[GetParam ()];
  // With 2 threads the next scan is read, and a scan's outputs written, while another is
  // filtered: every case must end the same way.
  for (const char *threads : {"1", "2"})
  {
    SCOPED_TRACE (std::string ("--threads ") + threads);
    Fixture fx;
    const std::string args = c.setup (fx);
    const arcfilter_test::Run r =
      fx.runExe (PCD_FILTER_EXE, args + " -q --threads " + threads, c.id == "disk_full" ? "ulimit -f 100;" : "");
    EXPECT_EQ (r.rc, c.rc) << c.id << ": " << r.err;
    if (c.message.empty ())
      EXPECT_EQ (r.err, "") << c.id;
    else
    {
      EXPECT_EQ (arcfilter_test::countLines (r.err), 1u) << c.id << ": " << r.err;
      EXPECT_NE (r.err.find (c.message), std::string::npos) << c.id << ": " << r.err;
      EXPECT_EQ (r.err.rfind ("pcd_filter: ", 0), 0u) << c.id << ": " << r.err;
    }
    if (c.check)
      c.check (fx);
  }
}

INSTANTIATE_TEST_SUITE_P (Matrix, BadInput, ::testing::Range<std::size_t> (0, cases ().size ()),
                          [] (const ::testing::TestParamInfo<std::size_t> &i) { return cases ()[i.param].id; });

TEST (BadInputDocs, EveryCaseIsInTheTable)
{
  const std::string doc = readAll (fs::path (ARCFILTER_SOURCE_DIR) / "docs" / "reliability.md");
  ASSERT_FALSE (doc.empty ()) << "docs/reliability.md missing";
  for (const auto &c : cases ())
    EXPECT_NE (doc.find ("`" + c.id + "`"), std::string::npos) << c.id << " is not in docs/reliability.md";
}
