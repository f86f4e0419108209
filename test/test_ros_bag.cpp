// ROS 1 bags as input: RosBagSource against an analytic trajectory, and pcd_filter on a bag
// against pcd_filter on the same scans and poses as PCD files.
#include <arcfilter/io/pcd_sequence_writer.h>
#include <arcfilter/ros/ros_bag_source.h>

#include <pcl/io/pcd_io.h>

#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/PointCloud2.h>
#include <nav_msgs/Odometry.h>
#include <tf2_msgs/TFMessage.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numeric>
#include <random>

#include "cli_utils.h"
#include "test_utils.h"

namespace fs = std::filesystem;
using arcfilter_test::Fixture;
using arcfilter_test::countLines;
using arcfilter_test::loadJson;

namespace
{
  constexpr double kT0 = 100.0;  // the bag's first cloud stamp, s

  // body in world at time t: along x at 2 m/s, turning about z at 0.1 rad/s.
  Eigen::Isometry3d
  bodyPose (double t)
  {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity ();
    T.translation () = Eigen::Vector3d (5.0 + 2.0 * (t - kT0), 0.3, 3.0);
    T.linear () = Eigen::AngleAxisd (0.1 * (t - kT0), Eigen::Vector3d::UnitZ ()).toRotationMatrix ();
    return T;
  }

  // sensor in body: mounted on its side, 0.2 m ahead.
  Eigen::Isometry3d
  mount ()
  {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity ();
    T.translation () = Eigen::Vector3d (0.2, 0.0, -0.1);
    T.linear () = Eigen::AngleAxisd (M_PI / 2, Eigen::Vector3d::UnitX ()).toRotationMatrix ();
    return T;
  }

  geometry_msgs::TransformStamped
  transform (const std::string &parent, const std::string &child, double t, const Eigen::Isometry3d &T)
  {
    geometry_msgs::TransformStamped m;
    m.header.frame_id = parent;
    m.header.stamp = ros::Time (t);
    m.child_frame_id = child;
    m.transform.translation.x = T.translation ().x ();
    m.transform.translation.y = T.translation ().y ();
    m.transform.translation.z = T.translation ().z ();
    const Eigen::Quaterniond q (T.linear ());
    m.transform.rotation.x = q.x ();
    m.transform.rotation.y = q.y ();
    m.transform.rotation.z = q.z ();
    m.transform.rotation.w = q.w ();
    return m;
  }

  /** A flight past a ground plane and a wall with arc particles, as a VLP-16-like driver records
    * it: x y z intensity (float32), ring (uint16) and label (uint32) in a 32-byte point with
    * padding; tf world -> body at 50 Hz (not in step with the clouds), body -> sensor static.
    * \a tf false leaves the transforms out; \a second_topic adds another cloud topic. */
  void
  writeBag (const fs::path &file, int scans, bool tf = true, bool second_topic = false, bool odometry = false)
  {
    rosbag::Bag bag (file.string (), rosbag::bagmode::Write);
    std::mt19937 rng (3);
    std::normal_distribution<float> noise (0.f, 0.02f);
    std::uniform_real_distribution<float> u (-1.f, 1.f), inten (0.f, 60.f);
    std::vector<Eigen::Vector3d> structure;
    for (double x = 0.0; x < 40.0; x += 0.4)
      for (double y = -8.0; y < 8.0; y += 0.4)
        structure.emplace_back (x, y, 0.0);
    for (double x = 0.0; x < 40.0; x += 0.4)
      for (double z = 0.0; z < 6.0; z += 0.4)
        structure.emplace_back (x, 8.0, z);
    if (tf)
    {
      tf2_msgs::TFMessage st;
      st.transforms.push_back (transform ("body", "sensor", kT0 - 1.0, mount ()));
      bag.write ("/tf_static", ros::Time (kT0 - 1.0), st);
      for (double t = kT0 - 0.5; t < kT0 + 0.1 * scans + 0.5; t += 0.02)
      {
        tf2_msgs::TFMessage m;
        m.transforms.push_back (transform ("world", "body", t + 0.007, bodyPose (t + 0.007)));
        bag.write ("/tf", ros::Time (t + 0.007), m);
      }
    }
    if (odometry)  // a LIO's output instead of /tf: odom -> body at 20 Hz, body -> sensor static
    {
      tf2_msgs::TFMessage st;
      st.transforms.push_back (transform ("body", "sensor", kT0 - 1.0, mount ()));
      bag.write ("/tf_static", ros::Time (kT0 - 1.0), st);
      for (double t = kT0 - 0.5; t < kT0 + 0.1 * scans + 0.5; t += 0.05)
      {
        const auto tr = transform ("world", "body", t + 0.013, bodyPose (t + 0.013));
        nav_msgs::Odometry o;
        o.header = tr.header;
        o.child_frame_id = "body";
        o.pose.pose.position.x = tr.transform.translation.x;
        o.pose.pose.position.y = tr.transform.translation.y;
        o.pose.pose.position.z = tr.transform.translation.z;
        o.pose.pose.orientation = tr.transform.rotation;
        bag.write ("/odom", ros::Time (t + 0.013), o);
      }
    }
    for (int s = 0; s < scans; ++s)
    {
      const double t = kT0 + 0.1 * s;
      const Eigen::Isometry3d world_to_sensor = (bodyPose (t) * mount ()).inverse ();
      sensor_msgs::PointCloud2 c;
      c.header.frame_id = "sensor";
      c.header.stamp = ros::Time (t);
      c.header.seq = s;
      const char *names[] = {"x", "y", "z", "intensity", "ring", "label"};
      const std::uint32_t offsets[] = {0, 4, 8, 16, 20, 24};
      const std::uint8_t types[] = {7, 7, 7, 7, 4, 6};  // FLOAT32, UINT16, UINT32
      for (int f = 0; f < 6; ++f)
      {
        sensor_msgs::PointField pf;
        pf.name = names[f];
        pf.offset = offsets[f];
        pf.datatype = types[f];
        pf.count = 1;
        c.fields.push_back (pf);
      }
      c.point_step = 32;
      c.height = 1;
      auto add = [&] (const Eigen::Vector3d &w, std::uint32_t label) {
        const Eigen::Vector3f p = (world_to_sensor * w).cast<float> () + Eigen::Vector3f (noise (rng), noise (rng), noise (rng));
        std::uint8_t point[32] = {0};
        const float i = inten (rng);
        const std::uint16_t ring = static_cast<std::uint16_t> (c.data.size () / 32 % 16);
        std::memcpy (point, p.data (), 12);
        std::memcpy (point + 16, &i, 4);
        std::memcpy (point + 20, &ring, 2);
        std::memcpy (point + 24, &label, 4);
        c.data.insert (c.data.end (), point, point + 32);
      };
      for (const auto &w : structure)
        add (w, 0);
      for (int i = 0; i < 25; ++i)
        add (Eigen::Vector3d (20.0 + 20.0 * u (rng), 5.0 * u (rng), 14.0 + 8.0 * u (rng)), 1);
      c.width = static_cast<std::uint32_t> (c.data.size () / 32);
      c.row_step = c.width * c.point_step;
      c.is_dense = true;
      bag.write ("/velodyne_points", ros::Time (t + 0.03), c);  // recorded a little after its stamp
      if (second_topic)
        bag.write ("/other_points", ros::Time (t + 0.03), c);
    }
  }

  /** A bag of the PCD scans \a files (points in the sensor frame, the pose in VIEWPOINT) as a
    * driver records them: each on /velodyne_points in frame "sensor", 0.1 s apart, with the pose
    * on /tf (world -> sensor) at its stamp. */
  void
  writeBagOfScans (const fs::path &file, const std::vector<fs::path> &files)
  {
    rosbag::Bag bag (file.string (), rosbag::bagmode::Write);
    for (std::size_t s = 0; s < files.size (); ++s)
    {
      pcl::PCLPointCloud2 pcd;
      Eigen::Vector4f origin;
      Eigen::Quaternionf q;
      ASSERT_EQ (pcl::io::loadPCDFile (files[s].string (), pcd, origin, q), 0) << files[s];
      const double t = kT0 + 0.1 * static_cast<double> (s);
      Eigen::Isometry3d pose = Eigen::Isometry3d::Identity ();
      pose.translation () = origin.head<3> ().cast<double> ();
      pose.linear () = q.cast<double> ().toRotationMatrix ();
      tf2_msgs::TFMessage m;
      m.transforms.push_back (transform ("world", "sensor", t, pose));
      bag.write ("/tf", ros::Time (t), m);
      sensor_msgs::PointCloud2 c;
      c.header.frame_id = "sensor";
      c.header.stamp = ros::Time (t);
      c.header.seq = static_cast<std::uint32_t> (s);
      for (const auto &f : pcd.fields)
      {
        sensor_msgs::PointField pf;  // PCL's datatype codes are ROS's
        pf.name = f.name;
        pf.offset = f.offset;
        pf.datatype = f.datatype;
        pf.count = f.count;
        c.fields.push_back (pf);
      }
      c.height = pcd.height;
      c.width = pcd.width;
      c.point_step = pcd.point_step;
      c.row_step = pcd.row_step;
      c.is_bigendian = pcd.is_bigendian;
      c.is_dense = pcd.is_dense;
      c.data = pcd.data;
      bag.write ("/velodyne_points", ros::Time (t + 0.03), c);
    }
  }

  std::string
  slurp (const fs::path &p)
  {
    std::ifstream f (p, std::ios::binary);
    return std::string ((std::istreambuf_iterator<char> (f)), std::istreambuf_iterator<char> ());
  }

  /** The clouds of \a topic in \a bag, in order. */
  std::vector<sensor_msgs::PointCloud2::ConstPtr>
  clouds (const fs::path &bag, const std::string &topic)
  {
    rosbag::Bag b (bag.string ());
    std::vector<sensor_msgs::PointCloud2::ConstPtr> out;
    for (const rosbag::MessageInstance &m : rosbag::View (b, rosbag::TopicQuery (topic)))
      out.push_back (m.instantiate<sensor_msgs::PointCloud2> ());
    return out;
  }
}

TEST (RosBagSource, PosesComeFromTheTfChainAtEachCloudsStamp)
{
  Fixture fx;
  writeBag (fx.dir / "flight.bag", 12);
  arcfilter::RosBagSource source (fx.dir / "flight.bag", {});
  EXPECT_EQ (source.topic (), "/velodyne_points");
  EXPECT_EQ (source.worldFrame (), "world");
  ASSERT_EQ (source.size (), 12u);
  EXPECT_EQ (source.name (3), fx.dir / "flight.bag" / "000003.pcd");
  for (std::size_t i = 0; i < source.size (); ++i)
  {
    arcfilter::Scan scan;
    source.read (i, scan);
    const double t = kT0 + 0.1 * static_cast<double> (i);
    EXPECT_NEAR (scan.stamp, t, 1e-9);
    // tf2 interpolates linearly between the 50 Hz samples: exact for this trajectory's
    // translation, and its slerp is exact for a constant turn rate.
    const Eigen::Isometry3d truth = bodyPose (t) * mount ();
    EXPECT_LT ((scan.pose.t - truth.translation ()).norm (), 1e-9) << i;
    EXPECT_LT (scan.pose.q.angularDistance (Eigen::Quaterniond (truth.linear ())), 1e-9) << i;
    // Every field as the message holds it, the padding left out of nothing: 32-byte points.
    EXPECT_EQ (scan.blob->point_step, 32u);
    EXPECT_EQ (scan.blob->fields.size (), 6u);
    EXPECT_TRUE (scan.has_intensity);
    EXPECT_TRUE (scan.has_label);
    EXPECT_EQ (scan.points->size (), scan.blob->width);
  }
}

TEST (RosBagSource, PcdFilterOnABagKeepsWhatItKeepsOnTheSamePcdFiles)
{
  Fixture fx;
  writeBag (fx.dir / "flight.bag", 30);
  // The same scans and poses as PCD files: what the bag source reads, written with its poses.
  {
    arcfilter::RosBagSource source (fx.dir / "flight.bag", {});
    arcfilter::PcdSequenceWriter w (fx.dir / "pcd");
    for (std::size_t i = 0; i < source.size (); ++i)
    {
      arcfilter::Scan scan;
      source.read (i, scan);
      pcl::Indices all (scan.points->size ());
      std::iota (all.begin (), all.end (), 0);
      w.write (scan, all);
    }
  }
  for (const std::string filter : {"ratf", "tprf", "ror", "dror", "dsor", "lior", "none"})
    for (const std::string threads : {"1", "2"})
    {
      SCOPED_TRACE (filter + ", --threads " + threads);
      const std::string common = " -q --filter " + filter + " --threads " + threads;
      const fs::path a = fx.dir / ("bag_" + filter + threads), b = fx.dir / ("pcd_" + filter + threads);
      auto r = fx.run ((fx.dir / "flight.bag").string () + common + " --output-dir " + a.string () + " --map " +
                       a.string () + ".bt --metrics " + a.string () + ".json");
      ASSERT_EQ (r.rc, 0) << r.err;
      r = fx.run ((fx.dir / "pcd").string () + common + " --output-dir " + b.string () + " --map " + b.string () +
                  ".bt --metrics " + b.string () + ".json");
      ASSERT_EQ (r.rc, 0) << r.err;
      const auto ma = loadJson (a.string () + ".json"), mb = loadJson (b.string () + ".json");
      EXPECT_EQ (ma["points_kept"], mb["points_kept"]);
      EXPECT_EQ (ma["scans"].get<int> (), 30);
      for (int i = 0; i < 30; ++i)
      {
        char name[32];
        std::snprintf (name, sizeof name, "%06d.pcd", i);
        ASSERT_EQ (slurp (a / name), slurp (b / name)) << name;
      }
      EXPECT_EQ (slurp (a.string () + ".bt"), slurp (b.string () + ".bt"));
    }
  // pcd_evaluate reads the labels of the bag's clouds as it reads them from the PCD files.
  const auto eb = fx.runExe (PCD_EVALUATE_EXE, "--raw " + (fx.dir / "flight.bag").string () + " --filtered " +
                                                   (fx.dir / "bag_ratf1").string () + " --json");
  const auto ep = fx.runExe (PCD_EVALUATE_EXE, "--raw " + (fx.dir / "pcd").string () + " --filtered " +
                                                   (fx.dir / "pcd_ratf1").string () + " --json");
  ASSERT_EQ (eb.rc, 0) << eb.err;
  EXPECT_EQ (eb.out, ep.out);
  EXPECT_NE (eb.out.find ("\"point\""), std::string::npos);
  // A bag run reruns from its metrics too.
  const fs::path a = fx.dir / "bag_ratf1", c = fx.dir / "rerun";
  const auto r = fx.run ("-q --config " + a.string () + ".json --output-dir " + c.string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  for (int i = 0; i < 30; ++i)
  {
    char name[32];
    std::snprintf (name, sizeof name, "%06d.pcd", i);
    ASSERT_EQ (slurp (a / name), slurp (c / name)) << name;
  }
}

TEST (RosBagSource, BadBagsGiveOneClearLine)
{
  Fixture fx;
  writeBag (fx.dir / "two.bag", 3, true, true);
  writeBag (fx.dir / "notf.bag", 3, false);
  writeBag (fx.dir / "good.bag", 3);
  {
    const std::string bytes = slurp (fx.dir / "good.bag");
    std::ofstream (fx.dir / "truncated.bag", std::ios::binary) << bytes.substr (0, bytes.size () / 2);
  }
  std::ofstream (fx.dir / "text.bag") << "not a bag\n";
  struct Case
  {
    std::string args, message;
  };
  const std::vector<Case> cases = {
    {"two.bag", "two.bag: holds several PointCloud2 topics (/other_points, /velodyne_points): choose one with --topic"},
    {"two.bag --topic /lidar", "two.bag: has no PointCloud2 topic /lidar (it has /other_points, /velodyne_points)"},
    {"notf.bag", "notf.bag: has no /tf or /tf_static to place the clouds: record the transforms, or give --frame world"},
    {"good.bag --world-frame map", "000000.pcd: no transform from sensor to map at 100.000000000 s"},
    {"truncated.bag", "`rosbag reindex` may help"},
    {"text.bag", "`rosbag reindex` may help"},
    {"good.bag good.bag", "a .bag input is read alone"},
  };
  for (const auto &c : cases)
  {
    std::string args;
    std::istringstream words (c.args);
    for (std::string w; words >> w;)
      args += (w.size () > 4 && w.substr (w.size () - 4) == ".bag" ? (fx.dir / w).string () : w) + " ";
    const auto r = fx.run (args + "-q --output-dir " + (fx.dir / "out").string ());
    EXPECT_EQ (r.rc, 1) << c.args << ": " << r.err;
    EXPECT_EQ (countLines (r.err), 1u) << c.args << ": " << r.err;
    EXPECT_NE (r.err.find (c.message), std::string::npos) << c.args << ": " << r.err;
    EXPECT_EQ (r.err.rfind ("pcd_filter: error: ", 0), 0u) << r.err;
  }
  // Clouds already in the world frame need no tf; --topic picks one of several.
  auto r = fx.run ((fx.dir / "notf.bag").string () + " -q --frame world --metrics " + (fx.dir / "w.json").string ());
  EXPECT_EQ (r.rc, 0) << r.err;
  EXPECT_EQ (loadJson (fx.dir / "w.json")["scans"].get<int> (), 3);
  r = fx.run ((fx.dir / "two.bag").string () + " -q --topic /other_points --metrics " + (fx.dir / "t.json").string ());
  EXPECT_EQ (r.rc, 0) << r.err;
  // A bag's options on PCD input are refused.
  r = fx.run ((fx.dir / "out").string () + " -q --topic /velodyne_points");
  EXPECT_EQ (r.rc, 1);
  EXPECT_NE (r.err.find ("--topic is for a .bag input"), std::string::npos) << r.err;
}

TEST (RosBagWriter, OutputBagIsTheInputWithEachCloudFiltered)
{
  Fixture fx;
  writeBag (fx.dir / "flight.bag", 10);
  const auto r = fx.run ((fx.dir / "flight.bag").string () + " -q --output-dir " + (fx.dir / "out").string () +
                         " --output-bag " + (fx.dir / "filtered.bag").string () + " --removed-topic /arcs");
  ASSERT_EQ (r.rc, 0) << r.err;
  rosbag::Bag in ((fx.dir / "flight.bag").string ()), out ((fx.dir / "filtered.bag").string ());
  rosbag::View vin (in), vout (out, rosbag::TopicQuery (std::vector<std::string>{"/tf", "/tf_static", "/velodyne_points"}));
  rosbag::View arcs (out, rosbag::TopicQuery ("/arcs"));
  // Every message, in time order; the clouds with only their kept points.
  auto a = vin.begin ();
  auto b = vout.begin ();
  auto removed = arcs.begin ();
  int clouds = 0;
  for (; a != vin.end () && b != vout.end (); ++a, ++b)
  {
    ASSERT_EQ (a->getTopic (), b->getTopic ());
    ASSERT_EQ (a->getTime (), b->getTime ());
    EXPECT_EQ (a->getMD5Sum (), b->getMD5Sum ());
    if (a->getTopic () != "/velodyne_points")
    {
      EXPECT_EQ (a->size (), b->size ());
      continue;
    }
    const auto raw = a->instantiate<sensor_msgs::PointCloud2> ();
    const auto kept = b->instantiate<sensor_msgs::PointCloud2> ();
    ASSERT_NE (removed, arcs.end ());
    const auto gone = removed->instantiate<sensor_msgs::PointCloud2> ();
    ++removed;
    EXPECT_EQ (kept->header.stamp, raw->header.stamp);
    EXPECT_EQ (kept->header.frame_id, raw->header.frame_id);
    EXPECT_EQ (kept->header.seq, raw->header.seq);
    EXPECT_EQ (kept->fields, raw->fields);
    EXPECT_EQ (kept->point_step, 32u);
    EXPECT_EQ (gone->header.stamp, raw->header.stamp);
    EXPECT_EQ (kept->width + gone->width, raw->width);
    EXPECT_GT (gone->width, 0u);
    // The same points as the filtered PCD, in its order.
    char name[32];
    std::snprintf (name, sizeof name, "%06d.pcd", clouds++);
    arcfilter::Scan pcd;
    arcfilter::SequenceReader::readFile (fx.dir / "out" / name, pcd);
    ASSERT_EQ (pcd.points->size (), kept->width) << name;
    for (std::size_t i = 0; i < kept->width; ++i)
    {
      float xyz[3];
      std::memcpy (xyz, kept->data.data () + i * 32, 12);
      ASSERT_EQ (xyz[0], (*pcd.points)[i].x) << name << " point " << i;
      ASSERT_EQ (xyz[2], (*pcd.points)[i].z) << name << " point " << i;
    }
  }
  EXPECT_EQ (a, vin.end ());
  EXPECT_EQ (b, vout.end ());
  EXPECT_EQ (clouds, 10);
  // pcd_evaluate scores the output bag as it scores the filtered PCDs of the same run.
  const auto eb = fx.runExe (PCD_EVALUATE_EXE, "--raw " + (fx.dir / "flight.bag").string () + " --filtered " +
                                                   (fx.dir / "filtered.bag").string () + " --json");
  const auto ep = fx.runExe (PCD_EVALUATE_EXE, "--raw " + (fx.dir / "flight.bag").string () + " --filtered " +
                                                   (fx.dir / "out").string () + " --json");
  ASSERT_EQ (eb.rc, 0) << eb.err;
  EXPECT_EQ (eb.out, ep.out);
  EXPECT_NE (eb.out.find ("\"voxel\""), std::string::npos) << eb.out;
  const auto mismatch = fx.runExe (PCD_EVALUATE_EXE, "--raw " + (fx.dir / "out").string () + " --filtered " +
                                                         (fx.dir / "filtered.bag").string ());
  EXPECT_EQ (mismatch.rc, 1);
  EXPECT_NE (mismatch.err.find ("a filtered bag is scored against its raw bag"), std::string::npos) << mismatch.err;
  // Output bag options without a bag input are refused.
  const auto bad = fx.run ((fx.dir / "out").string () + " -q --output-bag " + (fx.dir / "x.bag").string ());
  EXPECT_EQ (bad.rc, 1);
  EXPECT_NE (bad.err.find ("--output-bag is for a .bag input"), std::string::npos) << bad.err;
}

TEST (RosBagSource, OdometryGivesThePosesWhenAsked)
{
  Fixture fx;
  writeBag (fx.dir / "odom.bag", 8, false, false, true);
  arcfilter::RosBagSource::Options o;
  o.odom_topic = "/odom";
  arcfilter::RosBagSource source (fx.dir / "odom.bag", o);
  EXPECT_EQ (source.worldFrame (), "world");
  for (std::size_t i = 0; i < source.size (); ++i)
  {
    arcfilter::Scan scan;
    source.read (i, scan);
    const Eigen::Isometry3d truth = bodyPose (kT0 + 0.1 * static_cast<double> (i)) * mount ();
    EXPECT_LT ((scan.pose.t - truth.translation ()).norm (), 1e-9) << i;
    EXPECT_LT (scan.pose.q.angularDistance (Eigen::Quaterniond (truth.linear ())), 1e-9) << i;
  }
  auto r = fx.run ((fx.dir / "odom.bag").string () + " -q --odom-topic /odom --metrics " + (fx.dir / "m.json").string ());
  EXPECT_EQ (r.rc, 0) << r.err;
  EXPECT_EQ (loadJson (fx.dir / "m.json")["scans"].get<int> (), 8);
  r = fx.run ((fx.dir / "odom.bag").string () + " -q --odom-topic /velodyne_points");
  EXPECT_EQ (r.rc, 1);
  EXPECT_NE (r.err.find ("--odom-topic /velodyne_points holds sensor_msgs/PointCloud2, not nav_msgs/Odometry"),
             std::string::npos) << r.err;
  r = fx.run ((fx.dir / "odom.bag").string () + " -q --odom-topic /nothing");
  EXPECT_EQ (r.rc, 1);
  EXPECT_NE (r.err.find ("--odom-topic /nothing: no nav_msgs/Odometry message in the bag"), std::string::npos) << r.err;
}

#ifdef ARCFILTER_NODE_EXE
TEST (RosNode, PublishesWhatPcdFilterKeepsFromTheBagPlayedIntoIt)
{
  Fixture fx;
  writeBag (fx.dir / "flight.bag", 30);
  for (const std::string filter : {"ratf", "tprf"})
  {
    SCOPED_TRACE (filter);
    const fs::path ref = fx.dir / (filter + "_ref.bag"), live = fx.dir / (filter + "_live.bag");
    const fs::path ref_map = fx.dir / (filter + "_ref.bt"), live_map = fx.dir / (filter + "_live.bt");
    auto r = fx.run ((fx.dir / "flight.bag").string () + " -q --filter " + filter + " --output-bag " + ref.string () +
                     " --removed-topic /removed --map " + ref_map.string ());
    ASSERT_EQ (r.rc, 0) << r.err;
    // A roscore of its own, the node on the bag's topic, rosbag play --clock and record.
    r = fx.runExe (ROS_NODE_PLAY, std::string (ARCFILTER_NODE_EXE) + " " + (fx.dir / "flight.bag").string () +
                                      " /velodyne_points " + live.string () + " _filter:=" + filter + " _map:=" +
                                      live_map.string () + " _tf_timeout:=5 _queue_size:=100");
    ASSERT_EQ (r.rc, 0) << r.err;
    EXPECT_NE (r.err.find ("30 clouds filtered, 0 dropped"), std::string::npos) << r.err;
    // Each cloud with what pcd_filter keeps of it, header and layout unchanged; the removed
    // points likewise; and the same map.
    for (const auto &[ours, theirs] : {std::pair<std::string, std::string>{"/velodyne_points", "/filtered"},
                                       std::pair<std::string, std::string>{"/removed", "/removed"}})
    {
      const auto want = clouds (ref, ours), got = clouds (live, theirs);
      ASSERT_EQ (got.size (), 30u) << theirs;
      ASSERT_EQ (want.size (), 30u) << ours;
      for (std::size_t i = 0; i < want.size (); ++i)
      {
        EXPECT_EQ (got[i]->header.stamp, want[i]->header.stamp) << theirs << " " << i;
        EXPECT_EQ (got[i]->header.frame_id, want[i]->header.frame_id) << theirs << " " << i;
        EXPECT_EQ (got[i]->fields, want[i]->fields) << theirs << " " << i;
        EXPECT_EQ (got[i]->width, want[i]->width) << theirs << " " << i;
        EXPECT_TRUE (got[i]->data == want[i]->data) << theirs << " " << i;
      }
    }
    EXPECT_EQ (slurp (live_map), slurp (ref_map));
    EXPECT_EQ (slurp (live_map.string () + ".origin"), slurp (ref_map.string () + ".origin"));
  }
}
#endif

#ifdef ARCFILTER_NODE_EXE
TEST (RosNode, CloudsWithoutTransformsAreDroppedWithAThrottledWarning)
{
  Fixture fx;
  writeBag (fx.dir / "no_tf.bag", 10, false);
  const std::string play = std::string (ARCFILTER_NODE_EXE) + " " + (fx.dir / "no_tf.bag").string () + " /velodyne_points " +
                           (fx.dir / "live.bag").string ();
  auto r = fx.runExe (ROS_NODE_PLAY, play + " _world_frame:=world _tf_timeout:=0.2");
  ASSERT_EQ (r.rc, 0) << r.err;
  EXPECT_NE (r.err.find ("0 clouds filtered, 10 dropped (10 without a transform)"), std::string::npos) << r.err;
  const std::string warning = "dropped: no transform from sensor to world within 0.20 s";
  std::size_t warnings = 0;
  for (auto at = r.err.find (warning); at != std::string::npos; at = r.err.find (warning, at + 1))
    ++warnings;
  EXPECT_GE (warnings, 1u) << r.err;
  EXPECT_LE (warnings, 2u) << r.err;  // one per 5 s, not one per cloud
  // Without a world frame named, the node waits for a tree that never comes.
  r = fx.runExe (ROS_NODE_PLAY, play + " _tf_timeout:=0.2");
  ASSERT_EQ (r.rc, 0) << r.err;
  EXPECT_NE (r.err.find ("no tf tree above sensor yet"), std::string::npos) << r.err;
  // Clouds already in the world frame need no tf, as with pcd_filter --frame world. These clouds
  // move (they are the sensor's): pcd_filter would find it and the node, which trusts its frames,
  // does not look, so pcd_filter is told to trust them too.
  r = fx.run ((fx.dir / "no_tf.bag").string () + " -q --frame world --registered --output-bag " + (fx.dir / "ref.bag").string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  r = fx.runExe (ROS_NODE_PLAY, play + " _frame:=world _queue_size:=100");
  ASSERT_EQ (r.rc, 0) << r.err;
  EXPECT_NE (r.err.find ("10 clouds filtered, 0 dropped"), std::string::npos) << r.err;
  const auto want = clouds (fx.dir / "ref.bag", "/velodyne_points"), got = clouds (fx.dir / "live.bag", "/filtered");
  ASSERT_EQ (got.size (), want.size ());
  for (std::size_t i = 0; i < want.size (); ++i)
    EXPECT_TRUE (got[i]->data == want[i]->data) << i;
}

TEST (RosNode, ParametersAreCheckedAsPcdFiltersOptionsAre)
{
  Fixture fx;
  writeBag (fx.dir / "flight.bag", 3);
  const std::string play = std::string (ARCFILTER_NODE_EXE) + " " + (fx.dir / "flight.bag").string () + " /velodyne_points " +
                           (fx.dir / "live.bag").string ();
  auto r = fx.runExe (ROS_NODE_PLAY, play + " _filtr:=tprf");
  EXPECT_EQ (r.rc, 2) << r.err;
  EXPECT_NE (r.err.find ("arcfilter_node: error: ~filtr is not a parameter of arcfilter_node"), std::string::npos) << r.err;
  r = fx.runExe (ROS_NODE_PLAY, play + " _radius:=2.0");
  EXPECT_EQ (r.rc, 2) << r.err;
  EXPECT_NE (r.err.find ("--radius does nothing with --filter ratf"), std::string::npos) << r.err;
  r = fx.runExe (ROS_NODE_PLAY, play + " _raycast:=5");
  EXPECT_EQ (r.rc, 2) << r.err;
  EXPECT_NE (r.err.find ("~raycast is a flag: set it to true or false"), std::string::npos) << r.err;
  // TPRF's batch schedule: scans released M at a time, the last ones at shutdown.
  r = fx.run ((fx.dir / "flight.bag").string () + " -q --filter tprf --batch --metrics " + (fx.dir / "m.json").string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  const auto kept = loadJson (fx.dir / "m.json")["points_kept"].get<long long> ();
  r = fx.runExe (ROS_NODE_PLAY, play + " _filter:=tprf _batch:=true _tf_timeout:=5");
  ASSERT_EQ (r.rc, 0) << r.err;
  EXPECT_NE (r.err.find ("3 clouds filtered, 0 dropped (0 without a transform); 16740 points in, " + std::to_string (kept) +
                         " kept"), std::string::npos) << r.err;
  EXPECT_EQ (clouds (fx.dir / "live.bag", "/filtered").size (), 3u);
  // --help needs no master.
  r = fx.runExe (ARCFILTER_NODE_EXE, "--help");
  EXPECT_EQ (r.rc, 0) << r.err;
  for (const char *s : {"input:=/velodyne_points", "~save_map", "--tf-timeout", "--ratf-tau-persist", "--map"})
    EXPECT_NE (r.out.find (s), std::string::npos) << s;
}
#endif

#ifdef ARCFILTER_NODE_EXE
TEST (RosNode, TheExampleLaunchFileRunsTheNodeWithListParameters)
{
  Fixture fx;
  writeBag (fx.dir / "flight.bag", 12);
  auto r = fx.run ((fx.dir / "flight.bag").string () + " -q --ratf-without weak --ratf-without reach --map " +
                   (fx.dir / "ref.bt").string () + " --metrics " + (fx.dir / "m.json").string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  const auto kept = loadJson (fx.dir / "m.json")["points_kept"].get<long long> ();
  // A list parameter is the repeated option.
  r = fx.runExe (ROS_NODE_PLAY, std::string (ARCFILTER_NODE_EXE) + " " + (fx.dir / "flight.bag").string () +
                                    " /velodyne_points " + (fx.dir / "live.bag").string () +
                                    " _ratf_without:=[weak,reach] _tf_timeout:=5 _queue_size:=100");
  ASSERT_EQ (r.rc, 0) << r.err;
  EXPECT_NE (r.err.find ("12 clouds filtered, 0 dropped (0 without a transform); 66960 points in, " + std::to_string (kept) +
                         " kept"), std::string::npos) << r.err;
  // examples/arcfilter.launch, found as the ROS package the build tree holds.
  r = fx.runExe (ROS_NODE_PLAY, std::string (ARCFILTER_LAUNCH) + " " + (fx.dir / "flight.bag").string () +
                                    " /velodyne_points " + (fx.dir / "launched.bag").string () + " map:=" +
                                    (fx.dir / "launched.bt").string (),
                 "ROS_PACKAGE_PATH=" + std::string (ARCFILTER_ROS_PACKAGE_PATH));
  ASSERT_EQ (r.rc, 0) << r.err;
  EXPECT_NE (r.err.find ("12 clouds filtered, 0 dropped"), std::string::npos) << r.err;
  r = fx.run ((fx.dir / "flight.bag").string () + " -q --map " + (fx.dir / "ref.bt").string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  EXPECT_EQ (slurp (fx.dir / "launched.bt"), slurp (fx.dir / "ref.bt"));
  EXPECT_EQ (clouds (fx.dir / "launched.bag", "/filtered").size (), 12u);
}
#endif

namespace
{
  /** \a in's messages, with cloud 0 made organized (16 rows, NaN points filling the last row),
    * cloud 1 empty and cloud 2 without its x field. */
  void
  writeOddClouds (const fs::path &in, const fs::path &out)
  {
    rosbag::Bag a (in.string ()), b (out.string (), rosbag::bagmode::Write);
    int cloud = 0;
    for (const rosbag::MessageInstance &m : rosbag::View (a))
    {
      auto c = m.instantiate<sensor_msgs::PointCloud2> ();
      if (!c)
      {
        b.write (m.getTopic (), m.getTime (), m, m.getConnectionHeader ());
        continue;
      }
      if (cloud == 0)
      {
        const std::uint32_t cols = (c->width + 15) / 16;
        std::vector<std::uint8_t> nan_point (32, 0);
        const float nan = std::numeric_limits<float>::quiet_NaN ();
        for (int k = 0; k < 3; ++k)
          std::memcpy (nan_point.data () + 4 * k, &nan, 4);
        while (c->data.size () < static_cast<std::size_t> (cols) * 16 * 32)
          c->data.insert (c->data.end (), nan_point.begin (), nan_point.end ());
        c->height = 16;
        c->width = cols;
        c->row_step = cols * 32;
        c->is_dense = false;
      }
      else if (cloud == 1)
      {
        c->width = 0;
        c->row_step = 0;
        c->data.clear ();
      }
      else if (cloud == 2)
        c->fields[0].name = "u";
      b.write (m.getTopic (), m.getTime (), *c);
      ++cloud;
    }
  }
}

TEST (RosBagSource, OrganizedEmptyAndFieldlessCloudsAndBadOutputs)
{
  Fixture fx;
  writeBag (fx.dir / "flight.bag", 6);
  writeOddClouds (fx.dir / "flight.bag", fx.dir / "odd.bag");
  const std::string odd = (fx.dir / "odd.bag").string ();
  // Cloud 2 has no x: one line naming it, and the clouds before it are in the output bag.
  auto r = fx.run (odd + " -q --output-bag " + (fx.dir / "stopped.bag").string ());
  EXPECT_EQ (r.rc, 1);
  EXPECT_EQ (countLines (r.err), 1u) << r.err;
  EXPECT_NE (r.err.find ("odd.bag/000002.pcd"), std::string::npos) << r.err;
  EXPECT_NE (r.err.find ("x"), std::string::npos) << r.err;
  // --skip-bad skips it and counts it.
  r = fx.run (odd + " -q --skip-bad --output-bag " + (fx.dir / "out.bag").string () + " --removed-topic /removed --metrics " +
              (fx.dir / "m.json").string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  const auto m = loadJson (fx.dir / "m.json");
  EXPECT_EQ (m["scans"].get<int> (), 5);
  EXPECT_EQ (m["scans_skipped"].get<int> (), 1);
  const auto raw = clouds (odd, "/velodyne_points"), kept = clouds (fx.dir / "out.bag", "/velodyne_points"),
             removed = clouds (fx.dir / "out.bag", "/removed");
  ASSERT_EQ (raw.size (), 6u);
  ASSERT_EQ (kept.size (), 5u);  // the fieldless cloud is left out, not passed on unfiltered
  ASSERT_EQ (removed.size (), 5u);
  // The organized cloud: every point kept or removed, its NaN points never kept.
  const std::size_t n0 = static_cast<std::size_t> (raw[0]->width) * raw[0]->height;
  EXPECT_EQ (raw[0]->height, 16u);
  EXPECT_EQ (kept[0]->height, 1u);
  EXPECT_EQ (kept[0]->width + removed[0]->width, n0);
  for (std::size_t i = 0; i < kept[0]->width; ++i)
  {
    float x;
    std::memcpy (&x, kept[0]->data.data () + i * 32, 4);
    ASSERT_TRUE (std::isfinite (x)) << i;
  }
  EXPECT_GE (removed[0]->width, n0 - 5580u);  // the NaN points at least
  EXPECT_TRUE (kept[0]->is_dense);
  EXPECT_FALSE (removed[0]->is_dense);  // NaN points among them
  // The empty cloud is an empty filtered cloud, with its header.
  EXPECT_EQ (kept[1]->width, 0u);
  EXPECT_EQ (kept[1]->header.stamp, raw[1]->header.stamp);
  EXPECT_EQ (kept[2]->header.stamp, raw[3]->header.stamp);
  // A topic of another type, and an output bag that cannot be written.
  r = fx.run (odd + " -q --topic /tf");
  EXPECT_EQ (r.rc, 1);
  EXPECT_NE (r.err.find ("topic /tf holds tf2_msgs/TFMessage, not sensor_msgs/PointCloud2"), std::string::npos) << r.err;
  r = fx.run (odd + " -q --skip-bad --output-bag " + (fx.dir / "m.json" / "dir.bag").string ());  // under a file
  EXPECT_EQ (r.rc, 1);
  EXPECT_EQ (countLines (r.err), 1u) << r.err;
  EXPECT_NE (r.err.find ("dir.bag"), std::string::npos) << r.err;
}

#ifdef ARCFILTER_NODE_EXE
TEST (RosNode, ATfTreeThatGrowsAboveTheChosenRootStopsTheNode)
{
  // The mount (body -> sensor, static) is there from the start, the odometry (world -> body)
  // only from 100.35 s on: the root first reached is body, then world.
  Fixture fx;
  writeBag (fx.dir / "flight.bag", 12);
  {
    rosbag::Bag a ((fx.dir / "flight.bag").string ()), b ((fx.dir / "late_tf.bag").string (), rosbag::bagmode::Write);
    for (const rosbag::MessageInstance &m : rosbag::View (a))
      if (!(m.getTopic () == "/tf" && m.getTime () < ros::Time (kT0 + 0.35)))
        b.write (m.getTopic (), m.getTime (), m, m.getConnectionHeader ());
  }
  const std::string play = std::string (ARCFILTER_NODE_EXE) + " " + (fx.dir / "late_tf.bag").string () + " /velodyne_points " +
                           (fx.dir / "live.bag").string () + " _map:=" + (fx.dir / "m.bt").string ();
  auto r = fx.runExe (ROS_NODE_PLAY, play);
  EXPECT_EQ (r.rc, 1) << r.err;
  EXPECT_NE (r.err.find ("the root of the tf tree above sensor is now world"), std::string::npos) << r.err;
  EXPECT_NE (r.err.find ("_world_frame:=world"), std::string::npos) << r.err;
  // Named, the world frame places every cloud whose transform exists; the first ones have none.
  r = fx.runExe (ROS_NODE_PLAY, play + " _world_frame:=world _tf_timeout:=0.3 _queue_size:=100");
  ASSERT_EQ (r.rc, 0) << r.err;
  EXPECT_NE (r.err.find ("8 clouds filtered, 4 dropped (4 without a transform)"), std::string::npos) << r.err;  // 0-3: no sample before them
}
#endif

#if defined(ARCFILTER_NODE_EXE) && defined(PCD_SIMULATE_EXE)
TEST (RosNode, ASamplingThatChangesDuringARunIsMeasuredAgain)
{
  // A bag of 60 scans of the simulated VLP-16 (0.2 deg), then 10 of the HDL-64E (0.17 deg, 4.4
  // times the returns). The node measures the sampling again at the first HDL-64E cloud, says so in
  // one line, and publishes what pcd_filter keeps of the same bag, which measures it there too.
  Fixture fx;
  std::vector<fs::path> files;
  for (const std::string sensor : {"vlp16", "hdl64"})
  {
    const fs::path d = fx.dir / sensor;
    const auto r = fx.runExe (PCD_SIMULATE_EXE, "--sensor " + sensor + " --scans " + (sensor == "vlp16" ? "60" : "10") + " -q -o " +
                                                    d.string ());
    ASSERT_EQ (r.rc, 0) << r.err;
    const auto in = arcfilter_test::pcdFiles (d);
    files.insert (files.end (), in.begin (), in.end ());
  }
  ASSERT_EQ (files.size (), 70u);
  const fs::path flight = fx.dir / "flight.bag", ref = fx.dir / "ref.bag", live = fx.dir / "live.bag";
  writeBagOfScans (flight, files);
  const std::string changed = "the sensor's sampling changed (rings, azimuth step 0.17 deg, was rings, azimuth step 0.2 deg)";
  auto r = fx.run (flight.string () + " --output-bag " + ref.string ());
  ASSERT_EQ (r.rc, 0) << r.err;
  EXPECT_NE (r.err.find ("000060.pcd: " + changed), std::string::npos) << r.err;
  r = fx.runExe (ROS_NODE_PLAY, std::string (ARCFILTER_NODE_EXE) + " " + flight.string () + " /velodyne_points " + live.string () +
                                    " _tf_timeout:=5 _queue_size:=100");
  ASSERT_EQ (r.rc, 0) << r.err;
  EXPECT_NE (r.err.find (changed), std::string::npos) << r.err;
  EXPECT_NE (r.err.find ("70 clouds filtered, 0 dropped"), std::string::npos) << r.err;
  const auto want = clouds (ref, "/velodyne_points"), got = clouds (live, "/filtered");
  ASSERT_EQ (want.size (), 70u);
  ASSERT_EQ (got.size (), 70u);
  for (std::size_t i = 0; i < want.size (); ++i)
  {
    EXPECT_EQ (got[i]->width, want[i]->width) << i;
    EXPECT_TRUE (got[i]->data == want[i]->data) << i;
  }
}
#endif
