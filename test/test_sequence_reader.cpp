#include <arcfilter/io/pcd_sequence_writer.h>
#include <arcfilter/io/scan_prefetcher.h>
#include <arcfilter/io/sequence_reader.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <thread>
#include <fstream>
#include <limits>
#include <random>

#include <pcl/io/pcd_io.h>

#include "test_utils.h"

namespace fs = std::filesystem;
using arcfilter::InputError;
using arcfilter::Scan;
using arcfilter::SequenceReader;

namespace
{
  struct TempDir
  {
    fs::path path;
    TempDir ()
    {
      path = fs::temp_directory_path () / ("arcfilter_test_" + std::to_string (::getpid ()) + "_" +
                                           ::testing::UnitTest::GetInstance ()->current_test_info ()->name ());
      fs::remove_all (path);
      fs::create_directories (path);
    }
    ~TempDir () { fs::remove_all (path); }
  };

  void
  writeText (const fs::path &p, const std::string &s)
  {
    std::ofstream f (p, std::ios::binary);
    f << s;
  }

  std::string
  errorOf (const fs::path &file)
  {
    Scan s;
    try
    {
      SequenceReader::readFile (file, s);
    }
    catch (const InputError &e)
    {
      return e.what ();
    }
    return "";
  }

  pcl::PointCloud<arcfilter::PointXYZIL>
  smallCloud ()
  {
    pcl::PointCloud<arcfilter::PointXYZIL> c;
    c.push_back ({1.f, 2.f, 3.f, 40.f, 0u});
    c.push_back ({4.f, 5.f, 6.f, 5.f, 1u});
    c.push_back ({7.f, 8.f, 9.f, 0.5f, 0u});
    c.sensor_origin_ = Eigen::Vector4f (10.f, 20.f, 30.f, 0.f);
    c.sensor_orientation_ = Eigen::Quaternionf (Eigen::AngleAxisf (0.5f, Eigen::Vector3f::UnitZ ()));
    return c;
  }
}

TEST (SequenceReader, NaturalOrder)
{
  EXPECT_TRUE (SequenceReader::naturalLess ("scan2.pcd", "scan10.pcd"));
  EXPECT_FALSE (SequenceReader::naturalLess ("scan10.pcd", "scan2.pcd"));
  EXPECT_TRUE (SequenceReader::naturalLess ("a.pcd", "b.pcd"));
  EXPECT_TRUE (SequenceReader::naturalLess ("000009.pcd", "000010.pcd"));
  EXPECT_TRUE (SequenceReader::naturalLess ("x99999999999999999999999.pcd", "x100000000000000000000000.pcd"));
  EXPECT_FALSE (SequenceReader::naturalLess ("s1.pcd", "s1.pcd"));
  // Decimal stamps by value, and letters without case: the same order on every machine.
  std::vector<std::string> stamps = {"100.5.pcd", "100.25.pcd", "100.75.pcd", "99.9.pcd", "100.pcd"};
  std::sort (stamps.begin (), stamps.end (), SequenceReader::naturalLess);
  EXPECT_EQ (stamps, (std::vector<std::string>{"99.9.pcd", "100.pcd", "100.25.pcd", "100.5.pcd", "100.75.pcd"}));
  std::vector<std::string> names = {"Scan3.pcd", "scan2.pcd", "SCAN10.pcd", "scan1.pcd"};
  std::sort (names.begin (), names.end (), SequenceReader::naturalLess);
  EXPECT_EQ (names, (std::vector<std::string>{"scan1.pcd", "scan2.pcd", "Scan3.pcd", "SCAN10.pcd"}));
  // Ties in value and case are still ordered, one way.
  EXPECT_TRUE (SequenceReader::naturalLess ("A.pcd", "a.pcd"));
  EXPECT_FALSE (SequenceReader::naturalLess ("a.pcd", "A.pcd"));
  EXPECT_TRUE (SequenceReader::naturalLess ("1.5.pcd", "1.50.pcd"));
  EXPECT_FALSE (SequenceReader::naturalLess ("1.50.pcd", "1.5.pcd"));
  EXPECT_TRUE (SequenceReader::naturalLess ("7.pcd", "007.pcd"));
}

TEST (SequenceReader, ListsDirectoriesFilesAndListFiles)
{
  TempDir d;
  const auto c = smallCloud ();
  for (const char *n : {"scan10.pcd", "scan2.pcd", "scan1.PCD"})
    pcl::io::savePCDFileBinary ((d.path / n).string (), c);
  writeText (d.path / "notes.txt.bak", "x");
  writeText (d.path / "._scan2.pcd", "a Mac's resource fork");  // hidden: not a scan
  writeText (d.path / ".scan5.pcd.tmp-77", "a write in progress");
  writeText (d.path / ".hidden.pcd", "x");
  fs::create_directories (d.path / "sub");
  auto files = SequenceReader::listInputs ({d.path.string ()});
  ASSERT_EQ (files.size (), 3u);
  EXPECT_EQ (files[0].filename (), "scan1.PCD");
  EXPECT_EQ (files[1].filename (), "scan2.pcd");
  EXPECT_EQ (files[2].filename (), "scan10.pcd");

  writeText (d.path / "list.txt", "# order given here\nscan10.pcd\n\n  scan2.pcd  \n");
  files = SequenceReader::listInputs ({(d.path / "list.txt").string ()});
  ASSERT_EQ (files.size (), 2u);
  EXPECT_EQ (files[0].filename (), "scan10.pcd");
  files = SequenceReader::listInputs ({"@" + (d.path / "list.txt").string (), (d.path / "scan1.PCD").string ()});
  EXPECT_EQ (files.size (), 3u);
  // A UTF-8 byte order mark is not part of the first path.
  writeText (d.path / "bom.txt", "\xEF\xBB\xBFscan2.pcd\nscan10.pcd\n");
  files = SequenceReader::listInputs ({(d.path / "bom.txt").string ()});
  ASSERT_EQ (files.size (), 2u);
  EXPECT_EQ (files[0], d.path / "scan2.pcd");

  EXPECT_THROW (SequenceReader::listInputs ({(d.path / "sub").string ()}), InputError);
  EXPECT_THROW (SequenceReader::listInputs ({(d.path / "missing").string ()}), InputError);
  writeText (d.path / "bad.txt", "nothere.pcd\n");
  EXPECT_THROW (SequenceReader::listInputs ({(d.path / "bad.txt").string ()}), InputError);
  try
  {
    SequenceReader::listInputs ({(d.path / "sub").string ()});
  }
  catch (const InputError &e)
  {
    EXPECT_EQ (std::string (e.what ()), (d.path / "sub").string () + ": directory has no .pcd files");
  }
}

TEST (SequenceReader, ReadsFieldsAndViewpoint)
{
  TempDir d;
  const auto c = smallCloud ();
  pcl::io::savePCDFileBinary ((d.path / "a.pcd").string (), c);
  SequenceReader r ({d.path / "a.pcd"}, 10.0);
  Scan s;
  ASSERT_TRUE (r.next (s));
  EXPECT_TRUE (s.has_intensity);
  EXPECT_TRUE (s.has_label);
  ASSERT_EQ (s.points->size (), 3u);
  EXPECT_EQ ((*s.points)[1].label, 1u);
  EXPECT_EQ ((*s.points)[2].intensity, 0.5f);
  EXPECT_NEAR ((s.pose.t - Eigen::Vector3d (10, 20, 30)).norm (), 0.0, 1e-6);
  EXPECT_NEAR (s.pose.q.angularDistance (Eigen::Quaterniond (Eigen::AngleAxisd (0.5, Eigen::Vector3d::UnitZ ()))), 0.0, 1e-6);
  EXPECT_FALSE (r.next (s));

  // xyz only, as double, with an extra field: converted, flags off.
  writeText (d.path / "b.pcd",
             "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z ring\nSIZE 8 8 8 2\nTYPE F F F U\nCOUNT 1 1 1 1\n"
             "WIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n1.5 2.5 3.5 7\nnan 0 0 3\n");
  ASSERT_EQ (errorOf (d.path / "b.pcd"), "");
  SequenceReader::readFile (d.path / "b.pcd", s);
  EXPECT_FALSE (s.has_intensity);
  EXPECT_FALSE (s.has_label);
  EXPECT_EQ ((*s.points)[0].x, 1.5f);
  EXPECT_EQ (s.non_finite, 1u);
}

TEST (SequenceReader, BadFilesGiveOneLineErrors)
{
  TempDir d;
  const auto c = smallCloud ();
  writeText (d.path / "empty.pcd", "");
  EXPECT_EQ (errorOf (d.path / "empty.pcd"), (d.path / "empty.pcd").string () + ": empty file (0 bytes)");
  EXPECT_NE (errorOf (d.path / "missing.pcd").find ("no such file"), std::string::npos);

  pcl::io::savePCDFileBinary ((d.path / "full.pcd").string (), c);
  std::ifstream in (d.path / "full.pcd", std::ios::binary);
  std::string bytes ((std::istreambuf_iterator<char> (in)), std::istreambuf_iterator<char> ());
  writeText (d.path / "truncated.pcd", bytes.substr (0, bytes.size () - 10));
  EXPECT_EQ (errorOf (d.path / "truncated.pcd"), (d.path / "truncated.pcd").string () + ": truncated binary data: " +
                                                  std::to_string (3 * 20 - 10) + " of 60 bytes");

  const std::string head = "VERSION 0.7\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\n";
  writeText (d.path / "noxyz.pcd", "VERSION 0.7\nFIELDS a b c\n" + head.substr (12) + "VIEWPOINT 0 0 0 1 0 0 0\nDATA ascii\n1 2 3\n");
  EXPECT_NE (errorOf (d.path / "noxyz.pcd").find ("no x, y and z"), std::string::npos);
  writeText (d.path / "dup.pcd", "VERSION 0.7\nFIELDS x y x\n" + head.substr (12) + "VIEWPOINT 0 0 0 1 0 0 0\nDATA ascii\n1 2 3\n");
  EXPECT_NE (errorOf (d.path / "dup.pcd").find ("duplicated field 'x'"), std::string::npos);
  writeText (d.path / "vpnan.pcd", "VERSION 0.7\nFIELDS x y z\n" + head.substr (12) + "VIEWPOINT nan 0 0 1 0 0 0\nDATA ascii\n1 2 3\n");
  EXPECT_NE (errorOf (d.path / "vpnan.pcd").find ("VIEWPOINT"), std::string::npos);
  writeText (d.path / "vpzero.pcd", "VERSION 0.7\nFIELDS x y z\n" + head.substr (12) + "VIEWPOINT 0 0 0 0 0 0 0\nDATA ascii\n1 2 3\n");
  EXPECT_NE (errorOf (d.path / "vpzero.pcd").find ("quaternion"), std::string::npos);
  writeText (d.path / "garbage.pcd", "this is not a point cloud\n");
  EXPECT_NE (errorOf (d.path / "garbage.pcd").find ("unknown header line 'this'"), std::string::npos);
  writeText (d.path / "points.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\n"
                                    "POINTS 3\nDATA ascii\n1 2 3\n4 5 6\n");
  EXPECT_NE (errorOf (d.path / "points.pcd").find ("POINTS 3 disagrees with WIDTH x HEIGHT = 2"), std::string::npos);
  writeText (d.path / "short.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 3\nHEIGHT 1\n"
                                   "DATA ascii\n1 2 3\n4 5 6\n");
  EXPECT_NE (errorOf (d.path / "short.pcd").find ("truncated ascii data: 2 of 3 points"), std::string::npos);

  // binary_compressed: intact reads back; a flipped byte in the block is caught.
  pcl::PCDWriter wr;
  wr.writeBinaryCompressed ((d.path / "c.pcd").string (), c);
  Scan sc;
  SequenceReader::readFile (d.path / "c.pcd", sc);
  ASSERT_EQ (sc.points->size (), 3u);
  EXPECT_EQ ((*sc.points)[2].z, 9.f);
  EXPECT_EQ ((*sc.points)[1].label, 1u);
  std::ifstream cin (d.path / "c.pcd", std::ios::binary);
  std::string cbytes ((std::istreambuf_iterator<char> (cin)), std::istreambuf_iterator<char> ());
  writeText (d.path / "ctrunc.pcd", cbytes.substr (0, cbytes.size () - 5));
  EXPECT_NE (errorOf (d.path / "ctrunc.pcd").find ("truncated compressed data"), std::string::npos);
  std::string corrupt = cbytes;
  // The block's first byte is an LZF control byte; 0xff makes it a back-reference before the
  // start of the output, which the decompressor must reject. (A flipped literal byte cannot be
  // detected: PCD has no checksum.)
  corrupt[corrupt.find ("DATA binary_compressed\n") + 23 + 8] = static_cast<char> (0xff);
  writeText (d.path / "ccorrupt.pcd", corrupt);
  EXPECT_NE (errorOf (d.path / "ccorrupt.pcd"), "");
}

// The reader decompresses with liblzf, PCL's writer compresses with its own copy of LZF: a large
// cloud with long repeats (back-references of every length) must read back exactly as pcl::io
// reads it, and a damaged block must give an error, never a crash or a short cloud.
TEST (SequenceReader, BinaryCompressedFromPclReadsAsPclReadsIt)
{
  TempDir d;
  pcl::PointCloud<arcfilter::PointXYZIL> c;
  std::mt19937 rng (3);
  std::uniform_real_distribution<float> u (-50.f, 50.f);
  for (int i = 0; i < 30000; ++i)
  {
    // Runs of a repeated grid, broken by random points: both literals and back-references.
    const bool random = i % 97 < 13;
    c.push_back (arcfilter::PointXYZIL (random ? u (rng) : 0.25f * (i % 40), random ? u (rng) : 0.5f * (i / 40 % 30),
                                        random ? u (rng) : 1.f, static_cast<float> (i % 7), static_cast<std::uint32_t> (i % 97 == 5)));
  }
  c.width = static_cast<std::uint32_t> (c.size ());
  c.height = 1;
  c.sensor_origin_ = Eigen::Vector4f (1.f, 2.f, 3.f, 0.f);
  const fs::path file = d.path / "big.pcd";
  ASSERT_EQ (pcl::io::savePCDFileBinaryCompressed (file.string (), c), 0);

  pcl::PointCloud<arcfilter::PointXYZIL> ref;
  ASSERT_EQ (pcl::io::loadPCDFile (file.string (), ref), 0);
  Scan sc;
  SequenceReader::readFile (file, sc);
  ASSERT_EQ (sc.points->size (), ref.size ());
  for (std::size_t i = 0; i < ref.size (); ++i)
  {
    const auto &a = (*sc.points)[i], &b = ref[i];
    ASSERT_TRUE (a.x == b.x && a.y == b.y && a.z == b.z && a.intensity == b.intensity && a.label == b.label) << i;
  }
  EXPECT_EQ (sc.blob->data.size (), static_cast<std::size_t> (sc.blob->point_step) * ref.size ());

  std::ifstream in (file, std::ios::binary);
  const std::string bytes ((std::istreambuf_iterator<char> (in)), std::istreambuf_iterator<char> ());
  const std::size_t block = bytes.find ("DATA binary_compressed\n") + 23;
  std::uint32_t csize = 0;
  std::memcpy (&csize, bytes.data () + block, 4);
  ASSERT_GT (csize, 100u);
  // Every byte of the block 0xff: back-references before the start of the output.
  std::string ff = bytes;
  std::fill (ff.begin () + static_cast<std::ptrdiff_t> (block + 8), ff.begin () + static_cast<std::ptrdiff_t> (block + 8 + csize), '\xff');
  writeText (d.path / "ff.pcd", ff);
  EXPECT_NE (errorOf (d.path / "ff.pcd").find ("corrupt compressed block"), std::string::npos);
  // The block cut short, with its size field saying so: fewer bytes than the header needs.
  std::string cut = bytes.substr (0, block + 8 + csize / 2);
  const std::uint32_t half = csize / 2;
  std::memcpy (&cut[block], &half, 4);
  writeText (d.path / "cut.pcd", cut);
  EXPECT_NE (errorOf (d.path / "cut.pcd").find ("corrupt compressed block"), std::string::npos);
}

TEST (SequenceReader, PosesOverrideAndCountMismatch)
{
  TempDir d;
  const auto c = smallCloud ();
  pcl::io::savePCDFileBinary ((d.path / "0.pcd").string (), c);
  pcl::io::savePCDFileBinary ((d.path / "1.pcd").string (), c);
  SequenceReader r (SequenceReader::listInputs ({d.path.string ()}), 5.0);
  EXPECT_THROW (r.setPoses (std::vector<arcfilter::Pose> (3)), std::invalid_argument);
  std::vector<arcfilter::Pose> poses (2);
  poses[1].t = Eigen::Vector3d (1, 1, 1);
  r.setPoses (poses);
  Scan s;
  ASSERT_TRUE (r.next (s));
  EXPECT_TRUE (s.pose.t.isZero ());
  ASSERT_TRUE (r.next (s));
  EXPECT_EQ (s.pose.t, Eigen::Vector3d (1, 1, 1));
  EXPECT_DOUBLE_EQ (s.stamp, 0.2);
}

TEST (PcdSequenceWriter, KeepsEveryFieldAndTheViewpoint)
{
  TempDir d;
  auto c = smallCloud ();
  pcl::io::savePCDFileBinary ((d.path / "in.pcd").string (), c);
  Scan s;
  SequenceReader::readFile (d.path / "in.pcd", s);
  arcfilter::PcdSequenceWriter w (d.path / "out");
  const auto written = w.write (s, {0, 2});
  EXPECT_EQ (written, d.path / "out" / "in.pcd");
  pcl::PointCloud<arcfilter::PointXYZIL> back;
  ASSERT_EQ (pcl::io::loadPCDFile ((d.path / "out" / "in.pcd").string (), back), 0);
  ASSERT_EQ (back.size (), 2u);
  EXPECT_EQ (back[1].x, 7.f);
  EXPECT_EQ (back[1].intensity, 0.5f);
  EXPECT_EQ (back[0].label, 0u);
  EXPECT_TRUE (back.sensor_origin_.isApprox (c.sensor_origin_));
  EXPECT_TRUE (back.sensor_orientation_.isApprox (c.sensor_orientation_));

  // The VIEWPOINT survives exactly, also where PCL's writer would round it to 6 digits.
  c.sensor_origin_ = Eigen::Vector4f (4538.1274f, -98765.4375f, 0.12345679f, 0.f);
  pcl::io::savePCDFileBinary ((d.path / "far.pcd").string (), c);  // PCL's own writer
  Scan far;
  SequenceReader::readFile (d.path / "far.pcd", far);
  EXPECT_NE ((*far.points).sensor_origin_.x (), c.sensor_origin_.x ());  // rounded by PCL: 4538.13
  EXPECT_EQ (Eigen::Vector3f (far.viewpoint_origin.cast<float> ()), Eigen::Vector3f (far.points->sensor_origin_.head<3> ()));
  // The writer writes the scan's VIEWPOINT, not its points' origin.
  far.viewpoint_origin = c.sensor_origin_.head<3> ().cast<double> ();
  w.write (far, {0});
  Scan again;
  SequenceReader::readFile (d.path / "out" / "far.pcd", again);
  EXPECT_EQ (again.points->sensor_origin_, c.sensor_origin_);
  EXPECT_EQ (again.viewpoint_orientation.coeffs (), far.viewpoint_orientation.coeffs ());
  // No temporary left behind.
  std::size_t n = 0;
  for (const auto &e : fs::directory_iterator (d.path / "out"))
    n += e.is_regular_file () ? 1 : 0;
  EXPECT_EQ (n, 2u);

  writeText (d.path / "afile", "x");
  EXPECT_THROW (arcfilter::PcdSequenceWriter (d.path / "afile"), InputError);
}

TEST (PcdSequenceWriter, GeoreferencedViewpointAndFloat64PointsComeBackExactly)
{
  TempDir d;
  // UTM coordinates: a float holds 512361.872 as 512361.875 and 5412332.3 as 5412332.5.
  writeText (d.path / "utm.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\n"
                                 "VIEWPOINT 512361.872 5412332.300 101.25 0.7071067811865476 0 0 0.7071067811865476\n"
                                 "POINTS 2\nDATA ascii\n512370.123 5412340.456 99.5\n512380.001 5412350.002 98.25\n");
  Scan s;
  SequenceReader::readFile (d.path / "utm.pcd", s);
  EXPECT_EQ (s.pose.t, Eigen::Vector3d (512361.872, 5412332.3, 101.25));
  arcfilter::PcdSequenceWriter w (d.path / "out");
  w.write (s, {1});
  std::ifstream f (d.path / "out" / "utm.pcd", std::ios::binary);
  const std::string text ((std::istreambuf_iterator<char> (f)), std::istreambuf_iterator<char> ());
  EXPECT_NE (text.find ("\nVIEWPOINT 512361.872 5412332.3 101.25 0.7071067811865476 0 0 0.7071067811865476\n"),
             std::string::npos) << text.substr (0, 300);
  Scan back;
  SequenceReader::readFile (d.path / "out" / "utm.pcd", back);
  EXPECT_EQ (back.pose.t, s.pose.t);
  // The local frame takes the kilometres away in double, before the float cloud.
  const Eigen::Vector3d origin = arcfilter::localOrigin (back, true);
  EXPECT_EQ (origin, Eigen::Vector3d (512000.0, 5412000.0, 0.0));
  pcl::PointCloud<arcfilter::PointXYZIL> local;
  arcfilter::toWorldFrame (back, true, local, origin);
  ASSERT_EQ (local.size (), 1u);
  EXPECT_FLOAT_EQ (local[0].x, 380.001f);
  EXPECT_FLOAT_EQ (local[0].y, 350.002f);
  EXPECT_FLOAT_EQ (local[0].z, 98.25f);
  EXPECT_FLOAT_EQ (local.sensor_origin_.x (), 361.872f);
  // In the sensor frame the origin comes from the pose.
  EXPECT_EQ (arcfilter::localOrigin (back, false), Eigen::Vector3d (512000.0, 5412000.0, 0.0));
  Scan near;
  EXPECT_EQ (arcfilter::localOrigin (near, false), Eigen::Vector3d::Zero ());
}

TEST (PcdSequenceWriter, WritesTheKeptPointsInOrderAcrossRunsAndGaps)
{
  // Runs of consecutive points are copied at once when the file's fields have no padding; gaps,
  // a repeated and an out-of-order index, ASCII input and a padded layout must come out as
  // PCL reads them point by point.
  TempDir d;
  pcl::PointCloud<arcfilter::PointXYZIL> c;
  for (int i = 0; i < 40; ++i)
    c.push_back ({static_cast<float> (i), 2.f * i, -3.f * i, 0.25f * i, static_cast<std::uint32_t> (i % 3)});
  const pcl::Indices kept = {0, 1, 2, 3, 7, 8, 20, 21, 22, 5, 5, 39};
  auto expectKept = [&] (const fs::path &file) {
    pcl::PointCloud<arcfilter::PointXYZIL> back;
    ASSERT_EQ (pcl::io::loadPCDFile (file.string (), back), 0);
    ASSERT_EQ (back.size (), kept.size ());
    for (std::size_t j = 0; j < kept.size (); ++j)
    {
      const auto &a = back[j], &b = c[static_cast<std::size_t> (kept[j])];
      EXPECT_EQ (a.x, b.x);
      EXPECT_EQ (a.y, b.y);
      EXPECT_EQ (a.z, b.z);
      EXPECT_EQ (a.intensity, b.intensity);
      EXPECT_EQ (a.label, b.label);
    }
  };
  arcfilter::PcdSequenceWriter w (d.path / "out");
  pcl::io::savePCDFileBinary ((d.path / "bin.pcd").string (), c);
  pcl::io::savePCDFileASCII ((d.path / "ascii.pcd").string (), c);
  for (const char *name : {"bin.pcd", "ascii.pcd"})
  {
    Scan s;
    SequenceReader::readFile (d.path / name, s);
    w.write (s, kept);
    SCOPED_TRACE (name);
    expectKept (d.path / "out" / name);
  }
  // A typed cloud's blob keeps its alignment padding (x y z at 0-11, intensity at 16).
  pcl::PCLPointCloud2 padded;
  pcl::toPCLPointCloud2 (c, padded);
  ASSERT_GT (padded.point_step, 20u);
  arcfilter::writePcdBinary ((d.path / "padded.pcd").string (), padded, c.sensor_origin_, c.sensor_orientation_,
                             nullptr, &kept);
  expectKept (d.path / "padded.pcd");
  const pcl::Indices outside = {0, 40};
  EXPECT_THROW (arcfilter::writePcdBinary ((d.path / "bad.pcd").string (), padded, c.sensor_origin_,
                                           c.sensor_orientation_, nullptr, &outside),
                std::runtime_error);
}

TEST (ScanPrefetcher, SameItemsInTheSameOrderReadAheadOrNot)
{
  using arcfilter::ScanPrefetcher;
  using Kind = ScanPrefetcher::Item::Kind;
  TempDir d;
  auto c = smallCloud ();
  std::vector<fs::path> files;
  for (int i = 0; i < 7; ++i)
  {
    const fs::path p = d.path / ("s" + std::to_string (i) + ".pcd");
    if (i == 2 || i == 5)
      writeText (p, "");  // bad files
    else
    {
      c.resize (static_cast<std::size_t> (i) + 1, c[0]);
      pcl::io::savePCDFileBinary (p.string (), c);
    }
    files.push_back (p);
  }
  for (const bool skip : {true, false})
  {
    std::vector<std::string> seen[5];
    for (const int mode : {0, 1, 2, 3, 4})  // inline; 1, 2 and 3 reading threads; driven by a thread of ours
    {
      SequenceReader reader (files);
      // With as many scans read ahead as threads, the threads read several scans at once. Driven,
      // the reading thread also prepares scans it read (the hook's result rides on the item).
      std::atomic<int> prepared_count{0};
      ScanPrefetcher::Prepare hook = [&] (const pcl::PointCloud<arcfilter::PointXYZIL> &w) {
        ++prepared_count;
        return std::shared_ptr<const void> (std::make_shared<std::size_t> (w.size ()));
      };
      const bool driven = mode == 4;
      ScanPrefetcher source (reader, false, skip, mode > 0, driven ? 3 : static_cast<std::size_t> (std::max (mode, 1)),
                             driven ? hook : ScanPrefetcher::Prepare (), driven ? 0u : static_cast<unsigned> (std::max (mode, 1)));
      std::atomic<bool> stop{false};
      std::thread driver;
      if (driven)
        driver = std::thread ([&] {
          while (!stop)
            if (!source.readAhead ())
              std::this_thread::yield ();
        });
      // Driven: the driver fills the read-ahead, then prepares what it holds; wait for that, so
      // that prepared items are handed over for sure.
      for (int wait = 0; driven && prepared_count.load () == 0 && wait < 10000; ++wait)
        std::this_thread::sleep_for (std::chrono::milliseconds (1));
      auto &log = seen[mode];
      for (int guard = 0; guard < 20; ++guard)
      {
        auto item = source.next ();
        if (item.kind == Kind::End)
          break;
        if (item.kind == Kind::Bad)
        {
          try
          {
            std::rethrow_exception (item.error);
          }
          catch (const InputError &e)
          {
            log.push_back (std::string ("bad ") + e.what () + " @" + std::to_string (item.position));
          }
          continue;
        }
        if (item.prepared)
        {
          EXPECT_EQ (*std::static_pointer_cast<const std::size_t> (item.prepared), item.world->size ());
        }
        // The world cloud is the scan moved by its VIEWPOINT pose.
        const Eigen::Vector3f w = (*item.world)[0].getVector3fMap ();
        const Eigen::Vector3f expect = c.sensor_orientation_ * Eigen::Vector3f (1.f, 2.f, 3.f) + c.sensor_origin_.head<3> ();
        EXPECT_LT ((w - expect).norm (), 1e-4f);
        log.push_back (item.scan.path.filename ().string () + " " + std::to_string (item.world->size ()) + " @" +
                       std::to_string (item.position));
      }
      EXPECT_EQ (source.next ().kind, Kind::End);  // and it stays so
      stop = true;
      if (driver.joinable ())
        driver.join ();
      if (driven)
      {
        EXPECT_GT (prepared_count.load (), 0);  // the driver prepared scans while ahead
      }
    }
    for (int mode = 1; mode < 5; ++mode)
      EXPECT_EQ (seen[0], seen[mode]) << "skip " << skip << " mode " << mode;
    const std::string bad2 = "bad " + (d.path / "s2.pcd").string () + ": empty file (0 bytes)";
    if (skip)
    {
      const std::vector<std::string> expect = {"s0.pcd 1 @1", "s1.pcd 2 @2", bad2 + " @3", "s3.pcd 4 @4", "s4.pcd 5 @5",
                                               "bad " + (d.path / "s5.pcd").string () + ": empty file (0 bytes) @6",
                                               "s6.pcd 7 @7"};
      EXPECT_EQ (seen[0], expect);
    }
    else
    {
      const std::vector<std::string> expect = {"s0.pcd 1 @1", "s1.pcd 2 @2", bad2 + " @2"};
      EXPECT_EQ (seen[0], expect);
    }
  }
  // Destroyed while its threads wait for room to put a scan: no hang.
  SequenceReader reader (files);
  for (const unsigned threads : {1u, 2u})
  {
    ScanPrefetcher source (reader, false, true, true, 1, ScanPrefetcher::Prepare (), threads);
    EXPECT_EQ (source.next ().kind, Kind::Scan);
  }
}
